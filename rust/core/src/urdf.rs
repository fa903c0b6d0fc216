//! URDF import (with the `urdf-rs` parser): a serial chain of revolute/continuous joints, with
//! fixed joints merged into their parent body. Joint origins with rpy, arbitrary axes,
//! inertial origins with rpy and links without inertial are supported. The arm is in air
//! unless hydrodynamic options are given; each link's Morison cylinder can be derived from
//! its cylinder or capsule collision geometry (docs/model.md §6).

use crate::config::{inertia_tensor, rpy_rotation};
use crate::error::{Error, Result};
use crate::friction::Friction;
use crate::hydro::Cylinder;
use crate::model::{Joint, Link, Model};
use nalgebra::{Matrix3, Vector3};

/// Options of the URDF import.
#[derive(Debug, Clone)]
pub struct UrdfOptions {
    /// Gravity in the base frame (m/s²). Default (0, 0, −9.81).
    pub gravity: Vector3<f64>,
    /// Water density ρ_w (kg/m³). Default 0: in air.
    pub water_density: f64,
    /// Link density ρ_arm for buoyancy (kg/m³). Default None: no buoyancy.
    pub link_density: Option<f64>,
    /// Derive each link's Morison cylinder from its cylinder/capsule collision geometry.
    pub cylinders_from_collision: bool,
    /// C_D of derived cylinders. Default 1.2.
    pub drag_coefficient: f64,
    /// C_A of derived cylinders. Default 1.0.
    pub added_mass_coefficient: f64,
    /// Water current (m/s, base frame). Default 0.
    pub current: Vector3<f64>,
    /// Time step (s). Default 0.001.
    pub dt: f64,
    /// Divergence speed (rad/s). Default 20.
    pub velocity_limit: f64,
}

impl Default for UrdfOptions {
    fn default() -> Self {
        UrdfOptions {
            gravity: Vector3::new(0.0, 0.0, -9.81),
            water_density: 0.0,
            link_density: None,
            cylinders_from_collision: false,
            drag_coefficient: 1.2,
            added_mass_coefficient: 1.0,
            current: Vector3::zeros(),
            dt: 0.001,
            velocity_limit: 20.0,
        }
    }
}

#[derive(Clone, Copy)]
struct Pose {
    r: Matrix3<f64>,
    p: Vector3<f64>,
}
impl Pose {
    fn identity() -> Self {
        Pose { r: Matrix3::identity(), p: Vector3::zeros() }
    }
    fn from_urdf(o: &urdf_rs::Pose) -> Self {
        Pose { r: rpy_rotation(*o.rpy), p: Vector3::from(*o.xyz) }
    }
    fn then(&self, o: &Pose) -> Pose {
        Pose { r: self.r * o.r, p: self.p + self.r * o.p }
    }
}

/// A body being assembled: mass, COM and inertia about the COM, in the body frame.
#[derive(Clone)]
struct Body {
    mass: f64,
    com: Vector3<f64>,
    inertia_com: Matrix3<f64>,
    cylinder: Option<Cylinder>,
}

impl Body {
    fn empty() -> Self {
        Body { mass: 0.0, com: Vector3::zeros(), inertia_com: Matrix3::zeros(), cylinder: None }
    }
    /// Add a rigid part (mass ≥ 0, inertia about its own COM) given in a frame at `pose`
    /// relative to the body frame: COM average and parallel axes (Steiner).
    fn merge(&mut self, mass: f64, com_local: Vector3<f64>, inertia_local: Matrix3<f64>, pose: &Pose) {
        let c2 = pose.p + pose.r * com_local;
        let i2 = pose.r * inertia_local * pose.r.transpose();
        let m = self.mass + mass;
        if m <= 0.0 {
            // Massless parts can still carry rotational inertia; the COM stays where it is.
            self.inertia_com += i2;
            return;
        }
        let c = (self.com * self.mass + c2 * mass) / m;
        let shift = |mi: f64, d: Vector3<f64>| (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mi;
        self.inertia_com = self.inertia_com + shift(self.mass, self.com - c) + i2 + shift(mass, c2 - c);
        self.mass = m;
        self.com = c;
    }
}

/// The deepest element nesting accepted. URDF needs about 6 (robot/link/collision/geometry/…);
/// the limit keeps the recursive parsers of `urdf-rs` far from the stack's end.
pub const MAX_XML_DEPTH: usize = 64;

/// Pre-scan with an iterative XML reader (`quick-xml`): refuse nesting deeper than
/// [`MAX_XML_DEPTH`] before the recursive parse can overflow the stack.
fn check_depth(text: &str, err: &impl Fn(&str, String, String) -> Error) -> Result<()> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(text);
    let mut depth = 0usize;
    loop {
        match reader.read_event() {
            Ok(Event::Start(_)) => {
                depth += 1;
                if depth > MAX_XML_DEPTH {
                    return Err(err(
                        "document",
                        format!("elements nested {depth} deep at byte {}", reader.buffer_position()),
                        format!("at most {MAX_XML_DEPTH} levels of nested elements"),
                    ));
                }
            }
            Ok(Event::End(_)) => depth = depth.saturating_sub(1),
            Ok(Event::Eof) => return Ok(()),
            Ok(_) => {}
            Err(e) => {
                return Err(err("document", format!("byte {}", reader.error_position()), format!("well-formed XML ({e})")));
            }
        }
    }
}

/// Import a URDF text. `file` is used in error messages.
pub fn model_from_urdf_str(text: &str, file: &str, opts: &UrdfOptions) -> Result<Model> {
    use std::collections::{HashMap, HashSet};
    let err = |field: &str, value: String, expected: String| Error::Urdf { file: file.into(), field: field.into(), value, expected };
    let msg = |field: &str, expected: String| err(field, String::new(), expected);
    check_depth(text, &err)?;
    for (name, v) in [("gravity", &opts.gravity), ("current", &opts.current)] {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(err(name, format!("{:?}", v.as_slice()), "finite numbers".into()));
        }
    }
    let robot = urdf_rs::read_from_string(text).map_err(|e| msg("document", format!("a URDF robot ({e})")))?;

    // Index links and joints once: loading is linear in the file's size.
    let mut link_by_name: HashMap<&str, &urdf_rs::Link> = HashMap::with_capacity(robot.links.len());
    for l in &robot.links {
        if link_by_name.insert(l.name.as_str(), l).is_some() {
            return Err(err("link name", format!("'{}'", l.name), "unique link names".into()));
        }
    }
    let mut joint_names: HashSet<&str> = HashSet::with_capacity(robot.joints.len());
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::with_capacity(robot.joints.len());
    let mut child_joints: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::with_capacity(robot.joints.len());
    for j in &robot.joints {
        let jf = |f: &str| format!("joint '{}' {f}", j.name);
        if !joint_names.insert(j.name.as_str()) {
            return Err(err("joint name", format!("'{}'", j.name), "unique joint names".into()));
        }
        if j.parent.link == j.child.link {
            return Err(err(&jf("parent/child"), format!("'{}'", j.child.link), "a child link other than the parent link (a link cannot be its own parent)".into()));
        }
        for (what, l) in [("parent", &j.parent.link), ("child", &j.child.link)] {
            if !link_by_name.contains_key(l.as_str()) {
                return Err(err(&jf(what), format!("'{l}'"), "the name of a link of the file".into()));
            }
        }
        if let Some(other) = parent_joint.insert(j.child.link.as_str(), j) {
            return Err(err(
                &format!("link '{}'", j.child.link),
                format!("child of joints '{}' and '{}'", other.name, j.name),
                "one parent joint per link: a URDF is a tree (two parents or a joint cycle)".into(),
            ));
        }
        child_joints.entry(j.parent.link.as_str()).or_default().push(j);
    }
    let roots: Vec<&urdf_rs::Link> = robot.links.iter().filter(|l| !parent_joint.contains_key(l.name.as_str())).collect();
    if roots.is_empty() {
        return Err(msg("joints", "a root link: every link is the child of a joint, so the joints form a cycle".into()));
    }
    if roots.len() != 1 {
        let names: Vec<&str> = roots.iter().take(5).map(|l| l.name.as_str()).collect();
        return Err(err("root links", format!("{} ({names:?}…)", roots.len()), "exactly one root link (a connected tree)".into()));
    }
    let mut joints = vec![];
    let mut bodies: Vec<Body> = vec![];
    let mut names = vec![];
    // `acc`: pose of the current link relative to the current moving body's frame.
    let mut acc = Pose::identity();
    let mut current = roots[0];
    let mut visited = 1usize;
    let finite = |field: String, v: &[f64]| -> Result<()> {
        match v.iter().find(|x| !x.is_finite()) {
            Some(_) => Err(err(&field, format!("{v:?}"), "finite numbers".into())),
            None => Ok(()),
        }
    };
    let origin_of = |field: String, o: &urdf_rs::Pose| -> Result<Pose> {
        finite(format!("{field} origin xyz"), &o.xyz[..])?;
        finite(format!("{field} origin rpy"), &o.rpy[..])?;
        Ok(Pose::from_urdf(o))
    };
    loop {
        let out: &[&urdf_rs::Joint] = child_joints.get(current.name.as_str()).map(|v| v.as_slice()).unwrap_or(&[]);
        if out.len() > 1 {
            return Err(err(
                &format!("link '{}'", current.name),
                format!("{} child joints", out.len()),
                "a serial chain: one child joint per link (branching trees are not supported)".into(),
            ));
        }
        let Some(j) = out.first() else { break };
        visited += 1;
        let child = link_by_name[j.child.link.as_str()];
        let jf = |f: &str| format!("joint '{}' {f}", j.name);
        let origin = origin_of(format!("joint '{}'", j.name), &j.origin)?;
        match j.joint_type {
            urdf_rs::JointType::Fixed => {
                acc = acc.then(&origin);
            }
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                if joints.len() >= crate::model::MAX_DOF {
                    return Err(err("joints", format!("more than {} revolute/continuous joints", crate::model::MAX_DOF), format!("1 to {} moving joints", crate::model::MAX_DOF)));
                }
                let place = acc.then(&origin);
                finite(jf("axis xyz"), &j.axis.xyz[..])?;
                let axis = Vector3::from(*j.axis.xyz);
                if !(axis.norm() > 1e-12) {
                    return Err(err(&jf("axis xyz"), format!("{:?}", &j.axis.xyz[..]), "a non-zero direction".into()));
                }
                let l = &j.limit;
                for (name, v) in [("limit lower", l.lower), ("limit upper", l.upper), ("limit effort", l.effort)] {
                    if v.is_nan() {
                        return Err(err(&jf(name), v.to_string(), "a number".into()));
                    }
                }
                if !(l.effort >= 0.0) {
                    return Err(err(&jf("limit effort"), l.effort.to_string(), "an effort ≥ 0 N·m".into()));
                }
                let (lo, hi) = if j.joint_type == urdf_rs::JointType::Revolute && l.lower < l.upper {
                    (if l.lower.is_finite() { l.lower } else { -1e9 }, if l.upper.is_finite() { l.upper } else { 1e9 })
                } else {
                    (-1e9, 1e9)
                };
                let friction = match &j.dynamics {
                    Some(d) => {
                        for (name, v) in [("dynamics friction", d.friction), ("dynamics damping", d.damping)] {
                            if !(v.is_finite() && v >= 0.0) {
                                return Err(err(&jf(name), v.to_string(), "a finite number ≥ 0".into()));
                            }
                        }
                        Friction { coulomb: [d.friction, 0.0], viscous: [d.damping, 0.0], exponent: [1.0, 0.0], ..Friction::none() }
                    }
                    None => Friction::none(),
                };
                joints.push(Joint {
                    name: j.name.clone(),
                    placement_rotation: place.r,
                    placement_translation: place.p,
                    axis: axis.normalize(),
                    armature: 0.0,
                    friction,
                    torque_limit: if l.effort > 0.0 && l.effort.is_finite() { l.effort } else { 1e6 },
                    position_limits: [lo, hi],
                    velocity_limit: opts.velocity_limit,
                });
                bodies.push(Body::empty());
                names.push(child.name.clone());
                acc = Pose::identity();
            }
            ref other => {
                return Err(err(
                    &jf("type"),
                    format!("{other:?}").to_lowercase(),
                    "revolute, continuous or fixed (other joint types are not supported)".into(),
                ))
            }
        }
        // The child link's inertial: checked, then merged into the current moving body.
        let lf = |f: &str| format!("link '{}' {f}", child.name);
        let inr = &child.inertial;
        let ip = acc.then(&origin_of(lf("inertial"), &inr.origin)?);
        let mass = inr.mass.value;
        if !(mass.is_finite() && mass >= 0.0) {
            return Err(err(&lf("inertial mass"), mass.to_string(), "a finite mass ≥ 0 kg".into()));
        }
        let i = &inr.inertia;
        let six = [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
        finite(lf("inertial inertia"), &six)?;
        let tensor = inertia_tensor(six);
        let scale = tensor.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if tensor.symmetric_eigenvalues().iter().any(|e| *e < -1e-9 * scale.max(1e-300)) {
            return Err(err(&lf("inertial inertia"), format!("{six:?}"), "a positive semi-definite inertia tensor (kg·m²)".into()));
        }
        if let Some(body) = bodies.last_mut() {
            body.merge(mass, Vector3::zeros(), tensor, &ip);
            if opts.cylinders_from_collision && body.cylinder.is_none() {
                for (k, c) in child.collision.iter().enumerate() {
                    let (radius, length) = match c.geometry {
                        urdf_rs::Geometry::Cylinder { radius, length } => (radius, length),
                        urdf_rs::Geometry::Capsule { radius, length } => (radius, length + 2.0 * radius),
                        _ => continue,
                    };
                    if !(radius.is_finite() && radius > 0.0 && length.is_finite() && length > 0.0) {
                        return Err(err(&lf(&format!("collision[{k}] geometry")), format!("radius {radius}, length {length}"), "a finite radius and length > 0 m".into()));
                    }
                    let pose = acc.then(&origin_of(lf(&format!("collision[{k}]")), &c.origin)?);
                    let axis = pose.r * Vector3::z();
                    body.cylinder = Some(Cylinder {
                        start: pose.p - axis * (length / 2.0),
                        axis,
                        length,
                        diameter: 2.0 * radius,
                        area: std::f64::consts::PI * radius * radius,
                        drag_coefficient: opts.drag_coefficient,
                        added_mass_coefficient: opts.added_mass_coefficient,
                    });
                    break;
                }
            }
        }
        current = child;
        if visited > robot.links.len() {
            // Unreachable with one parent per link and one root; kept as a guard against loops.
            return Err(msg("joints", "a tree (the chain revisits a link)".into()));
        }
    }
    if visited < robot.links.len() {
        // Every link has at most one parent and there is one root, so an unreached link has
        // ancestors that never reach the root: it lies on (or hangs from) a joint cycle.
        let reached: HashSet<&str> = {
            let mut s = HashSet::new();
            let mut l = roots[0].name.as_str();
            s.insert(l);
            while let Some(j) = child_joints.get(l).and_then(|v| v.first()) {
                l = j.child.link.as_str();
                s.insert(l);
            }
            s
        };
        let stray = robot.links.iter().find(|l| !reached.contains(l.name.as_str())).map(|l| l.name.clone()).unwrap_or_default();
        return Err(err(&format!("link '{stray}'"), "not connected to the root".into(), "a connected tree without joint cycles".into()));
    }
    if joints.is_empty() {
        return Err(msg("joints", "at least one revolute or continuous joint".into()));
    }
    let links = bodies
        .into_iter()
        .zip(names.iter().cloned())
        .map(|(b, name)| Link {
            name,
            mass: b.mass,
            com: b.com,
            inertia_com: b.inertia_com,
            density: opts.link_density.unwrap_or(f64::INFINITY),
            cylinder: b.cylinder,
        })
        .collect();
    let joint_names: Vec<String> = joints.iter().map(|j| j.name.clone()).collect();
    Model::new(robot.name.clone(), joints, links, opts.gravity, opts.water_density, opts.current, opts.dt, 4).map_err(|e| match e {
        Error::InvalidParameter { name, value, expected } => {
            // Model::new's `links[i].x` / `joints[i].x` in the file's names.
            let field = rename(&name, "links[", |i| names.get(i).map(|n| format!("link '{n}'")))
                .or_else(|| rename(&name, "joints[", |i| joint_names.get(i).map(|n| format!("joint '{n}'"))))
                .unwrap_or(name);
            err(&field, value, expected)
        }
        other => msg("model", other.to_string()),
    })
}

/// `prefix` + `i]` + `.rest` → `label(i) rest`.
fn rename(name: &str, prefix: &str, label: impl Fn(usize) -> Option<String>) -> Option<String> {
    let rest = name.strip_prefix(prefix)?;
    let (idx, tail) = rest.split_once(']')?;
    let l = label(idx.parse().ok()?)?;
    Some(format!("{l}{}", tail.replacen('.', " ", 1)))
}

/// Import a URDF file.
pub fn model_from_urdf(path: &std::path::Path, opts: &UrdfOptions) -> Result<Model> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::Io { path: file.clone(), message: e.to_string() })?;
    model_from_urdf_str(&text, &file, opts)
}

#[cfg(test)]
mod tests {
    use super::*;

    const LINK: &str = r#"<inertial><mass value="1.0"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>"#;

    fn link(name: &str) -> String {
        format!(r#"<link name="{name}">{LINK}</link>"#)
    }
    fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
        format!(r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>"#)
    }
    fn load(body: &str) -> Result<Model> {
        model_from_urdf_str(&format!("<robot name='r'>{body}</robot>"), "t.urdf", &UrdfOptions::default())
    }
    fn field_of(r: Result<Model>) -> (String, String) {
        match r {
            Err(Error::Urdf { file, field, value, .. }) => {
                assert_eq!(file, "t.urdf");
                (field, value)
            }
            other => panic!("expected a URDF error, got {other:?}"),
        }
    }

    #[test]
    fn a_two_link_arm_loads() {
        let m = load(&[link("base"), link("a"), link("b"), joint("j1", "revolute", "base", "a"), joint("j2", "continuous", "a", "b")].concat()).unwrap();
        assert_eq!(m.dof(), 2);
        assert_eq!(m.links[1].mass, 1.0);
    }

    #[test]
    fn a_joint_cycle_is_refused() {
        // base → a → b → a: link a has two parents.
        let body = [link("base"), link("a"), link("b"), joint("j1", "revolute", "base", "a"), joint("j2", "revolute", "a", "b"), joint("j3", "revolute", "b", "a")].concat();
        let (field, value) = field_of(load(&body));
        assert_eq!(field, "link 'a'");
        assert!(value.contains("j1") && value.contains("j3"), "{value}");
        // a → b → a with no root; and a cycle beside a valid chain.
        let body = [link("a"), link("b"), joint("j1", "fixed", "a", "b"), joint("j2", "fixed", "b", "a")].concat();
        assert_eq!(field_of(load(&body)).0, "joints");
        let body = [link("base"), link("x"), link("a"), link("b"), joint("j0", "revolute", "base", "x"), joint("j1", "fixed", "a", "b"), joint("j2", "fixed", "b", "a")].concat();
        let (field, value) = field_of(load(&body));
        assert!(field.starts_with("link '") && value.contains("not connected"), "{field} {value}");
    }

    #[test]
    fn a_link_that_is_its_own_parent_is_refused() {
        let body = [link("base"), link("a"), joint("j1", "revolute", "base", "a"), joint("j2", "revolute", "a", "a")].concat();
        let (field, value) = field_of(load(&body));
        assert_eq!((field.as_str(), value.as_str()), ("joint 'j2' parent/child", "'a'"));
    }

    #[test]
    fn deep_nesting_is_refused_before_parsing() {
        let n = 50_000;
        let body = format!("{}{}{}", "<x>".repeat(n), "", "</x>".repeat(n));
        let (field, value) = field_of(load(&body));
        assert_eq!(field, "document");
        assert!(value.contains(&format!("{} deep", MAX_XML_DEPTH + 1)), "{value}");
        // Nesting within the limit is fine (unknown elements are ignored by urdf-rs).
        let ok = format!("{}{}{}", "<x>".repeat(10), "", "</x>".repeat(10));
        load(&[ok, link("base"), link("a"), joint("j", "revolute", "base", "a")].concat()).unwrap();
    }

    #[test]
    fn thirty_thousand_fixed_joints_merge_into_one_body() {
        // Linear loading: a chain base → a (revolute) → f1 → … → f30000 (fixed), each 1 kg.
        let n = 30_000;
        let mut body = vec![link("base"), link("a"), joint("j", "revolute", "base", "a")];
        for k in 1..=n {
            body.push(link(&format!("f{k}")));
            body.push(joint(&format!("fj{k}"), "fixed", &if k == 1 { "a".to_string() } else { format!("f{}", k - 1) }, &format!("f{k}")));
        }
        let m = load(&body.concat()).unwrap();
        assert_eq!(m.dof(), 1);
        assert!((m.links[0].mass - (n + 1) as f64).abs() < 1e-6, "{}", m.links[0].mass);
        // Fixed joints 0.1 m apart along x: the COM is at the mean, 0.1·n/2 m (closed form).
        assert!((m.links[0].com.x - 0.1 * n as f64 / 2.0).abs() < 1e-6, "{}", m.links[0].com.x);
    }

    #[test]
    fn negative_and_non_finite_masses_and_inertias_are_refused() {
        let bad = |inertial: &str| {
            let l = format!(r#"<link name="a"><inertial>{inertial}</inertial></link>"#);
            field_of(load(&[link("base"), l, joint("j", "revolute", "base", "a")].concat()))
        };
        let ok_inertia = r#"<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#;
        assert_eq!(bad(&format!(r#"<mass value="-2"/>{ok_inertia}"#)), ("link 'a' inertial mass".into(), "-2".into()));
        assert_eq!(bad(&format!(r#"<mass value="inf"/>{ok_inertia}"#)).0, "link 'a' inertial mass");
        assert_eq!(bad(r#"<mass value="1"/><inertia ixx="-0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#).0, "link 'a' inertial inertia");
        assert_eq!(bad(r#"<mass value="1"/><inertia ixx="inf" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#).0, "link 'a' inertial inertia");
        assert_eq!(bad(&format!(r#"<origin xyz="0 inf 0"/><mass value="1"/>{ok_inertia}"#)).0, "link 'a' inertial origin xyz");
    }

    #[test]
    fn other_malformed_trees_are_refused() {
        assert_eq!(field_of(load(&[link("a"), link("a")].concat())).0, "link name");
        assert_eq!(field_of(load(&[link("base"), joint("j", "revolute", "base", "ghost")].concat())).0, "joint 'j' child");
        assert_eq!(field_of(load(&[link("base"), link("a"), joint("j", "prismatic", "base", "a")].concat())).0, "joint 'j' type");
        let neg = r#"<joint name="j" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><dynamics damping="-1" friction="0"/></joint>"#;
        assert_eq!(field_of(load(&[link("base"), link("a"), neg.to_string()].concat())).0, "joint 'j' dynamics damping");
        assert_eq!(field_of(load("<link name='a'>")).0, "document");
    }
}

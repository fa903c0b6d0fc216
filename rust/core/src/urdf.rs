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
    /// Add a rigid part given in a frame at `pose` relative to the body frame.
    fn merge(&mut self, mass: f64, com_local: Vector3<f64>, inertia_local: Matrix3<f64>, pose: &Pose) {
        if mass <= 0.0 {
            return;
        }
        let c2 = pose.p + pose.r * com_local;
        let i2 = pose.r * inertia_local * pose.r.transpose();
        let m = self.mass + mass;
        let c = (self.com * self.mass + c2 * mass) / m;
        let shift = |mi: f64, d: Vector3<f64>| (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mi;
        self.inertia_com = self.inertia_com + shift(self.mass, self.com - c) + i2 + shift(mass, c2 - c);
        self.mass = m;
        self.com = c;
    }
}

/// Import a URDF text. `file` is used in error messages.
pub fn model_from_urdf_str(text: &str, file: &str, opts: &UrdfOptions) -> Result<Model> {
    let err = |message: String| Error::Urdf { file: file.into(), message };
    let robot = urdf_rs::read_from_string(text).map_err(|e| err(format!("cannot parse: {e}")))?;
    let children: std::collections::HashSet<&str> = robot.joints.iter().map(|j| j.child.link.as_str()).collect();
    let roots: Vec<&urdf_rs::Link> = robot.links.iter().filter(|l| !children.contains(l.name.as_str())).collect();
    if roots.len() != 1 {
        return Err(err(format!("expected one root link, found {}", roots.len())));
    }
    let link_by_name = |name: &str| robot.links.iter().find(|l| l.name == name);
    let mut joints = vec![];
    let mut bodies: Vec<Body> = vec![];
    let mut names = vec![];
    // `acc`: pose of the current link relative to the current moving body's frame.
    let mut acc = Pose::identity();
    let mut current = roots[0];
    loop {
        let out: Vec<&urdf_rs::Joint> = robot.joints.iter().filter(|j| j.parent.link == current.name).collect();
        if out.len() > 1 {
            return Err(err(format!(
                "not a serial chain: link '{}' has {} child joints (branching trees are not supported)",
                current.name,
                out.len()
            )));
        }
        let Some(j) = out.first() else { break };
        let child = link_by_name(&j.child.link).ok_or_else(|| err(format!("joint '{}' names unknown child link '{}'", j.name, j.child.link)))?;
        let origin = Pose::from_urdf(&j.origin);
        match j.joint_type {
            urdf_rs::JointType::Fixed => {
                acc = acc.then(&origin);
            }
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                let place = acc.then(&origin);
                let axis = Vector3::from(*j.axis.xyz);
                if !(axis.norm() > 1e-12) {
                    return Err(err(format!("joint '{}' has a zero axis", j.name)));
                }
                let (lo, hi) = if j.joint_type == urdf_rs::JointType::Revolute && j.limit.lower < j.limit.upper {
                    (j.limit.lower, j.limit.upper)
                } else {
                    (-1e9, 1e9)
                };
                let friction = match &j.dynamics {
                    Some(d) => Friction {
                        coulomb: [d.friction, 0.0],
                        viscous: [d.damping, 0.0],
                        exponent: [1.0, 0.0],
                        ..Friction::none()
                    },
                    None => Friction::none(),
                };
                joints.push(Joint {
                    name: j.name.clone(),
                    placement_rotation: place.r,
                    placement_translation: place.p,
                    axis: axis.normalize(),
                    armature: 0.0,
                    friction,
                    torque_limit: if j.limit.effort > 0.0 { j.limit.effort } else { 1e6 },
                    position_limits: [lo, hi],
                    velocity_limit: opts.velocity_limit,
                });
                bodies.push(Body::empty());
                names.push(child.name.clone());
                acc = Pose::identity();
            }
            ref other => return Err(err(format!("joint '{}' has type {}: only revolute, continuous and fixed are supported", j.name, format!("{other:?}").to_lowercase()))),
        }
        // The child link's inertia (and cylinder) joins the current moving body.
        if let Some(body) = bodies.last_mut() {
            let inr = &child.inertial;
            let ip = acc.then(&Pose::from_urdf(&inr.origin));
            let i = &inr.inertia;
            let tensor = inertia_tensor([i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz]);
            body.merge(inr.mass.value, Vector3::zeros(), tensor, &ip);
            if opts.cylinders_from_collision && body.cylinder.is_none() {
                for c in &child.collision {
                    let (radius, length) = match c.geometry {
                        urdf_rs::Geometry::Cylinder { radius, length } => (radius, length),
                        urdf_rs::Geometry::Capsule { radius, length } => (radius, length + 2.0 * radius),
                        _ => continue,
                    };
                    let pose = acc.then(&Pose::from_urdf(&c.origin));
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
    }
    if joints.is_empty() {
        return Err(err("no revolute or continuous joint found".into()));
    }
    let links = bodies
        .into_iter()
        .zip(names)
        .map(|(b, name)| Link {
            name,
            mass: b.mass,
            com: b.com,
            inertia_com: b.inertia_com,
            density: opts.link_density.unwrap_or(f64::INFINITY),
            cylinder: b.cylinder,
        })
        .collect();
    Model::new(robot.name.clone(), joints, links, opts.gravity, opts.water_density, opts.current, opts.dt, 4)
        .map_err(|e| err(e.to_string()))
}

/// Import a URDF file.
pub fn model_from_urdf(path: &std::path::Path, opts: &UrdfOptions) -> Result<Model> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::Io { path: file.clone(), message: e.to_string() })?;
    model_from_urdf_str(&text, &file, opts)
}

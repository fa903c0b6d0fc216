//! The arm file format (TOML via serde). The paper's arm (`data/paper_arm.toml`) is written in
//! it, and so are users' arms. Every field, its unit and its default is documented here and
//! in `docs/model-format.md`; unknown fields are errors. Errors name the file, the field and
//! the value.

use crate::error::{Error, Result};
use crate::friction::{Friction, FrictionLaw};
use crate::hydro::Cylinder;
use crate::model::{Joint, Link, Model};
use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::Deserialize;

/// Top level of an arm file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmFile {
    /// Model name. Default: the file stem.
    pub name: Option<String>,
    /// Time step h (s). Default 0.001 (1 kHz, docs/model.md §7).
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Gravity in the base frame (m/s²). Default [0, 0, −9.7988] (docs/model.md §1).
    #[serde(default = "default_gravity", deserialize_with = "exact")]
    pub gravity: [f64; 3],
    /// Gauss–Legendre points per cylinder, 1–8. Default 4 (docs/model.md §6).
    #[serde(default = "default_gauss")]
    pub gauss_points: usize,
    /// Water properties. Default: density 1000 kg/m³, no current.
    #[serde(default)]
    pub water: WaterSpec,
    /// Defaults for every joint and link.
    #[serde(default)]
    pub defaults: DefaultsSpec,
    /// The joints, base to tip: `[[joint]]` tables.
    pub joint: Vec<JointSpec>,
}

fn default_dt() -> f64 {
    0.001
}
fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.7988]
}
fn default_gauss() -> usize {
    4
}

/// `[water]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaterSpec {
    /// ρ_w (kg/m³). Default 1000. 0 means "in air" (no buoyancy, drag or added mass).
    #[serde(default = "default_water_density")]
    pub density: f64,
    /// Uniform current in the base frame (m/s). Default [0, 0, 0].
    #[serde(default, deserialize_with = "exact")]
    pub current: [f64; 3],
}
fn default_water_density() -> f64 {
    1000.0
}
impl Default for WaterSpec {
    fn default() -> Self {
        WaterSpec { density: 1000.0, current: [0.0; 3] }
    }
}

/// `[defaults]`: values every joint/link takes unless it sets its own.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DefaultsSpec {
    /// τ_max (N·m). Default 100.
    #[serde(default = "d_torque")]
    pub torque_limit: f64,
    /// Position limits (rad). Default ±170° = ±2.9671.
    #[serde(default = "d_limits", deserialize_with = "exact")]
    pub position_limits: [f64; 2],
    /// Divergence speed (rad/s). Default 3.
    #[serde(default = "d_vel")]
    pub velocity_limit: f64,
    /// Link density ρ_arm (kg/m³) for buoyancy. Default: none (no buoyancy).
    pub density: Option<f64>,
    /// C_D. Default 1.2.
    #[serde(default = "d_cd")]
    pub drag_coefficient: f64,
    /// C_A. Default 1.0.
    #[serde(default = "d_ca")]
    pub added_mass_coefficient: f64,
    /// Friction sign regularisation ε (rad/s). Default 0.02.
    #[serde(default = "d_eps")]
    pub friction_epsilon: f64,
    /// Speed above which friction continues linearly (rad/s). Default 2.
    #[serde(default = "d_lin")]
    pub friction_linear_above: f64,
    /// Reference speed of the normalised friction law (rad/s); absent: the literal law.
    pub friction_omega_ref: Option<f64>,
}
fn d_torque() -> f64 {
    100.0
}
fn d_limits() -> [f64; 2] {
    let l = 170f64.to_radians();
    [-l, l]
}
fn d_vel() -> f64 {
    3.0
}
fn d_cd() -> f64 {
    1.2
}
fn d_ca() -> f64 {
    1.0
}
fn d_eps() -> f64 {
    0.02
}
fn d_lin() -> f64 {
    2.0
}
impl Default for DefaultsSpec {
    fn default() -> Self {
        DefaultsSpec {
            torque_limit: d_torque(),
            position_limits: d_limits(),
            velocity_limit: d_vel(),
            density: None,
            drag_coefficient: d_cd(),
            added_mass_coefficient: d_ca(),
            friction_epsilon: d_eps(),
            friction_linear_above: d_lin(),
            friction_omega_ref: None,
        }
    }
}

/// Craig's modified DH parameters of a joint: Rx(α) Tx(a) Rz(θ) Tz(d).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DhSpec {
    /// α_{i−1} (rad).
    pub alpha: f64,
    /// a_{i−1} (m).
    pub a: f64,
    /// d_i (m).
    pub d: f64,
}

/// A joint placement as in URDF: translation then roll-pitch-yaw (fixed axes X, Y, Z).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OriginSpec {
    /// Translation (m). Default 0.
    #[serde(default, deserialize_with = "exact")]
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw (rad). Default 0.
    #[serde(default, deserialize_with = "exact")]
    pub rpy: [f64; 3],
}

/// `[joint.friction]`, eqs. (14)–(17): each pair is [value at 0 °C, slope per °C].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionSpec {
    /// [f_c0 (N·m), f_c1 (N·m/°C)].
    #[serde(deserialize_with = "exact")]
    pub coulomb: [f64; 2],
    /// [f_v0, f_v1].
    #[serde(deserialize_with = "exact")]
    pub viscous: [f64; 2],
    /// [δ0, δ1 (1/°C)].
    #[serde(deserialize_with = "exact")]
    pub exponent: [f64; 2],
}

/// One `[[joint]]` table (a revolute joint and the link it moves).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// Name. Default `joint{i+1}`.
    pub name: Option<String>,
    /// Modified DH placement (give this or `origin`).
    pub dh: Option<DhSpec>,
    /// URDF-like placement (give this or `dh`).
    pub origin: Option<OriginSpec>,
    /// Rotation axis in the joint frame. Default [0, 0, 1].
    #[serde(default, deserialize_with = "exact_opt")]
    pub axis: Option<[f64; 3]>,
    /// Rotor inertia I_motor (kg·m²). Default 0.
    #[serde(default)]
    pub armature: f64,
    /// τ_max (N·m). Default `[defaults].torque_limit`.
    pub torque_limit: Option<f64>,
    /// (rad). Default `[defaults].position_limits`.
    #[serde(default, deserialize_with = "exact_opt")]
    pub position_limits: Option<[f64; 2]>,
    /// (rad/s). Default `[defaults].velocity_limit`.
    pub velocity_limit: Option<f64>,
    /// Friction law. Default: none.
    pub friction: Option<FrictionSpec>,
    /// The link this joint moves.
    pub link: LinkSpec,
}

/// `[joint.link]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkSpec {
    /// Name. Default `link{i+1}`.
    pub name: Option<String>,
    /// Mass (kg).
    pub mass: f64,
    /// COM in the link frame (m). Default 0.
    #[serde(default, deserialize_with = "exact")]
    pub com: [f64; 3],
    /// [I_xx, I_xy, I_xz, I_yy, I_yz, I_zz] (kg·m²), positive products convention
    /// (the tensor's off-diagonal entries, as in URDF).
    #[serde(deserialize_with = "exact")]
    pub inertia: [f64; 6],
    /// "origin" (about the link frame origin, as Table 1) or "com". Default "com".
    #[serde(default = "default_about")]
    pub inertia_about: String,
    /// ρ_arm (kg/m³). Default `[defaults].density`.
    pub density: Option<f64>,
    /// Morison cylinder. Default: none.
    pub cylinder: Option<CylinderSpec>,
}
fn default_about() -> String {
    "com".into()
}

/// `[joint.link.cylinder]`, docs/model.md §6.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderSpec {
    /// Start point in the link frame (m).
    #[serde(deserialize_with = "exact")]
    pub start: [f64; 3],
    /// Axis direction (normalised on load).
    #[serde(deserialize_with = "exact")]
    pub axis: [f64; 3],
    /// L (m).
    pub length: f64,
    /// D (m).
    pub diameter: f64,
    /// A (m²). Default π D²/4.
    pub area: Option<f64>,
    /// C_D. Default `[defaults].drag_coefficient`.
    pub drag_coefficient: Option<f64>,
    /// C_A. Default `[defaults].added_mass_coefficient`.
    pub added_mass_coefficient: Option<f64>,
}

/// A fixed-size array that refuses extra or missing elements (serde's own array visitor
/// silently drops extra ones): the error names the expected length and lands on the field.
fn exact<'de, D: serde::Deserializer<'de>, const N: usize>(d: D) -> std::result::Result<[f64; N], D::Error> {
    let v: Vec<f64> = Vec::deserialize(d)?;
    <[f64; N]>::try_from(v.as_slice())
        .map_err(|_| serde::de::Error::invalid_length(v.len(), &format!("exactly {N} numbers").as_str()))
}

/// [`exact`] for an optional field.
fn exact_opt<'de, D: serde::Deserializer<'de>, const N: usize>(d: D) -> std::result::Result<Option<[f64; N]>, D::Error> {
    exact(d).map(Some)
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Rx(α) of a modified-DH row (docs/model.md §1–§2). For α an exact multiple of π/2 (0, ±π/2,
/// ±π: the f64 nearest to it, as written `1.5707963267948966`) the entries are exactly 0 and ±1,
/// which is what the table means (libm's cos(π/2) is 6.1e-17): such a placement is a signed
/// permutation, whose zeros the kernel skips (docs/model.md §7).
pub fn dh_rotation(alpha: f64) -> Matrix3<f64> {
    let k = (alpha / std::f64::consts::FRAC_PI_2).round();
    if k.abs() <= 2.0 && k * std::f64::consts::FRAC_PI_2 == alpha {
        let (s, c) = match k as i64 {
            0 => (0.0, 1.0),
            1 => (1.0, 0.0),
            -1 => (-1.0, 0.0),
            _ => (0.0, -1.0),
        };
        return Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c);
    }
    Rotation3::from_axis_angle(&Vector3::x_axis(), alpha).into_inner()
}

/// Rotation of URDF roll-pitch-yaw: Rz(yaw) Ry(pitch) Rx(roll).
pub fn rpy_rotation(rpy: [f64; 3]) -> Matrix3<f64> {
    Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner()
}

/// Symmetric inertia tensor from [xx, xy, xz, yy, yz, zz].
pub fn inertia_tensor(i: [f64; 6]) -> Matrix3<f64> {
    Matrix3::new(i[0], i[1], i[2], i[1], i[3], i[4], i[2], i[4], i[5])
}

fn toml_error(file: &str, text: &str, e: toml::de::Error) -> Error {
    let (field, value, line) = match e.span() {
        Some(span) => {
            let at = floor_char_boundary(text, span.start.min(text.len()));
            let stop = floor_char_boundary(text, span.end.min(text.len())).max(at);
            let start = text[..at].rfind('\n').map(|p| p + 1).unwrap_or(0);
            let end = text[at..].find('\n').map(|p| p + at).unwrap_or(text.len());
            let line_no = text[..start].matches('\n').count() + 1;
            let l = text[start..end].trim();
            let (k, v) = l.split_once('=').map(|(k, v)| (k.trim(), v.trim())).unwrap_or((l, ""));
            let snippet = text[at..stop].trim();
            let key = field_path(text, start, at).unwrap_or_else(|| k.to_string());
            let value = if !snippet.is_empty() && snippet.len() < 200 { snippet } else { v };
            (key, value.to_string(), line_no)
        }
        None => ("<document>".into(), String::new(), 0),
    };
    Error::Config { file: file.into(), field, value, expected: format!("{} (line {line})", e.message().trim()) }
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The dotted path (`joint[2].friction.coulomb`) of the value that starts at byte `at` on the
/// line starting at `line_start`: the table header above it, the inline tables it is in and its key.
fn field_path(text: &str, line_start: usize, at: usize) -> Option<String> {
    let prefix = &text[line_start..at];
    // Keys of the inline tables still open before `at`, then the value's own key.
    let mut parts: Vec<String> = vec![];
    let mut key = String::new();
    let mut pending: Option<String> = None;
    for ch in prefix.chars() {
        match ch {
            '{' => parts.push(pending.take().unwrap_or_default()),
            '}' => {
                parts.pop();
            }
            '=' => {
                pending = Some(key.trim().trim_matches('"').to_string());
                key.clear();
            }
            ',' => key.clear(),
            c => key.push(c),
        }
    }
    let own = pending?;
    if own.is_empty() || !own.chars().all(|c| c.is_alphanumeric() || "_-.".contains(c)) {
        return None;
    }
    parts.push(own);
    // The enclosing table header: `[[joint]]` (counted), `[joint.link]`, `[water]`, ...
    let before = &text[..line_start];
    let mut header = String::new();
    for l in before.lines().rev() {
        let t = l.trim();
        if t.starts_with('[') {
            let name = t.trim_start_matches('[').split(']').next().unwrap_or("").trim();
            let mut segs: Vec<String> = name.split('.').map(|x| x.trim().to_string()).collect();
            if segs.first().map(|s| s == "joint").unwrap_or(false) {
                let idx = before.lines().filter(|x| x.trim().starts_with("[[joint]]")).count();
                segs[0] = format!("joint[{}]", idx.saturating_sub(1));
            }
            header = segs.join(".");
            break;
        }
    }
    let tail = parts.into_iter().filter(|p| !p.is_empty()).collect::<Vec<_>>().join(".");
    Some(if header.is_empty() { tail } else { format!("{header}.{tail}") })
}

/// Refuse NaN and ±inf anywhere in the file (TOML allows `nan` and `inf`), naming the field.
fn check_finite_values(file: &str, table: &toml::Table) -> Result<()> {
    fn walk(file: &str, path: &str, v: &toml::Value) -> Result<()> {
        match v {
            toml::Value::Float(x) if !x.is_finite() => Err(Error::Config {
                file: file.into(),
                field: path.into(),
                value: x.to_string(),
                expected: "a finite number".into(),
            }),
            toml::Value::Array(a) => {
                // An array of tables is `joint[i]`; an array of numbers is `com[k]`.
                a.iter().enumerate().try_for_each(|(i, x)| walk(file, &format!("{path}[{i}]"), x))
            }
            toml::Value::Table(t) => t.iter().try_for_each(|(k, x)| walk(file, &if path.is_empty() { k.clone() } else { format!("{path}.{k}") }, x)),
            _ => Ok(()),
        }
    }
    table.iter().try_for_each(|(k, v)| walk(file, k, v))
}

/// Parse an arm file's text. `file` is used in error messages.
pub fn model_from_toml_str(text: &str, file: &str) -> Result<Model> {
    let spec: ArmFile = toml::from_str(text).map_err(|e| toml_error(file, text, e))?;
    let table: toml::Table = toml::from_str(text).map_err(|e| toml_error(file, text, e))?;
    check_finite_values(file, &table)?;
    build(spec, file)
}

/// Read and parse an arm file.
pub fn model_from_file(path: &std::path::Path) -> Result<Model> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::Io { path: file.clone(), message: e.to_string() })?;
    model_from_toml_str(&text, &file)
}

fn build(spec: ArmFile, file: &str) -> Result<Model> {
    let cfg = |field: String, value: String, expected: &str| Error::Config {
        file: file.into(),
        field,
        value,
        expected: expected.into(),
    };
    let d = &spec.defaults;
    let mut joints = vec![];
    let mut links = vec![];
    if spec.joint.is_empty() || spec.joint.len() > crate::model::MAX_DOF {
        return Err(cfg("joint".into(), format!("{} tables", spec.joint.len()), "1 to 12 [[joint]] tables"));
    }
    for (i, j) in spec.joint.iter().enumerate() {
        let jf = |f: &str| format!("joint[{i}].{f}");
        let (rot, trans) = match (&j.dh, &j.origin) {
            (Some(dh), None) => {
                // Modified DH, docs/model.md §1–§2: Rx(α_{i−1}) Tx(a_{i−1}) then Tz(d_i) along the new z.
                let rx = dh_rotation(dh.alpha);
                (rx, Vector3::new(dh.a, 0.0, 0.0) + rx * Vector3::new(0.0, 0.0, dh.d))
            }
            (None, Some(o)) => (rpy_rotation(o.rpy), v3(o.xyz)),
            (None, None) => (Matrix3::identity(), Vector3::zeros()),
            (Some(_), Some(_)) => return Err(cfg(jf("dh"), "dh and origin".into(), "either `dh` or `origin`, not both")),
        };
        let axis = v3(j.axis.unwrap_or([0.0, 0.0, 1.0]));
        if !(axis.norm() > 1e-12) || axis.iter().any(|v| !v.is_finite()) {
            return Err(cfg(jf("axis"), format!("{:?}", j.axis), "a non-zero direction"));
        }
        let friction = match &j.friction {
            Some(f) => Friction {
                coulomb: f.coulomb,
                viscous: f.viscous,
                exponent: f.exponent,
                epsilon: d.friction_epsilon,
                linear_above: d.friction_linear_above,
                law: match d.friction_omega_ref {
                    Some(w) => FrictionLaw::Normalized { omega_ref: w },
                    None => FrictionLaw::Literal,
                },
            },
            None => Friction { epsilon: d.friction_epsilon, linear_above: d.friction_linear_above, ..Friction::none() },
        };
        joints.push(Joint {
            name: j.name.clone().unwrap_or(format!("joint{}", i + 1)),
            placement_rotation: rot,
            placement_translation: trans,
            axis: axis.normalize(),
            armature: j.armature,
            friction,
            torque_limit: j.torque_limit.unwrap_or(d.torque_limit),
            position_limits: j.position_limits.unwrap_or(d.position_limits),
            velocity_limit: j.velocity_limit.unwrap_or(d.velocity_limit),
        });
        let l = &j.link;
        let lf = |f: &str| format!("joint[{i}].link.{f}");
        let com = v3(l.com);
        let tensor = inertia_tensor(l.inertia);
        let inertia_com = match l.inertia_about.as_str() {
            "com" => tensor,
            // docs/model.md §3: Table 1's tensors are about the origin: I_C = I_O − m(|c|²𝟙 − c cᵀ).
            "origin" => tensor - l.mass * (Matrix3::identity() * com.norm_squared() - com * com.transpose()),
            other => return Err(cfg(lf("inertia_about"), format!("{other:?}"), "\"com\" or \"origin\"")),
        };
        let cylinder = match &l.cylinder {
            Some(c) => {
                let ax = v3(c.axis);
                if !(ax.norm() > 1e-12) {
                    return Err(cfg(lf("cylinder.axis"), format!("{:?}", c.axis), "a non-zero direction"));
                }
                Some(Cylinder {
                    start: v3(c.start),
                    axis: ax.normalize(),
                    length: c.length,
                    diameter: c.diameter,
                    area: c.area.unwrap_or(std::f64::consts::PI * c.diameter * c.diameter / 4.0),
                    drag_coefficient: c.drag_coefficient.unwrap_or(d.drag_coefficient),
                    added_mass_coefficient: c.added_mass_coefficient.unwrap_or(d.added_mass_coefficient),
                })
            }
            None => None,
        };
        links.push(Link {
            name: l.name.clone().unwrap_or(format!("link{}", i + 1)),
            mass: l.mass,
            com,
            inertia_com,
            density: l.density.or(d.density).unwrap_or(f64::INFINITY),
            cylinder,
        });
    }
    let name = spec.name.clone().unwrap_or_else(|| {
        std::path::Path::new(file).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or("arm".into())
    });
    Model::new(name, joints, links, v3(spec.gravity), spec.water.density, v3(spec.water.current), spec.dt, spec.gauss_points)
        .map_err(|e| match e {
            Error::InvalidParameter { name, value, expected } => Error::Config {
                file: file.into(),
                field: rename_field(&name),
                value,
                expected,
            },
            Error::NonFinite { name, index, value } => Error::Config {
                file: file.into(),
                field: format!("{}[{index}]", rename_field(&name)),
                value: value.to_string(),
                expected: "a finite number".into(),
            },
            other => other,
        })
}

/// Model::new's field names (`links[i].x`, `joints[i].x`) in the file's terms.
fn rename_field(name: &str) -> String {
    if let Some(rest) = name.strip_prefix("links[") {
        let (idx, tail) = rest.split_once(']').unwrap_or((rest, ""));
        return format!("joint[{idx}].link{tail}");
    }
    if let Some(rest) = name.strip_prefix("joints[") {
        return format!("joint[{rest}");
    }
    name.to_string()
}

/// The seed paper's arm, docs/model.md §2–§9, from the shipped data file `data/paper_arm.toml`.
pub fn paper_model() -> Model {
    model_from_toml_str(PAPER_ARM_TOML, "paper_arm.toml").expect("the shipped paper_arm.toml is valid (tested)")
}

/// The text of the shipped paper-arm file.
pub const PAPER_ARM_TOML: &str = include_str!("../data/paper_arm.toml");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dh_rotation_is_exact_at_quarter_turns_and_libm_elsewhere() {
        use std::f64::consts::{FRAC_PI_2, PI};
        let libm = |a: f64| Rotation3::from_axis_angle(&Vector3::x_axis(), a).into_inner();
        for (alpha, c, s) in [(0.0, 1.0, 0.0), (FRAC_PI_2, 0.0, 1.0), (-FRAC_PI_2, 0.0, -1.0), (PI, -1.0, 0.0), (-PI, -1.0, 0.0)] {
            let r = dh_rotation(alpha);
            assert_eq!(r, Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c), "α = {alpha}");
            // What libm gives, to its rounding of cos(π/2) = 6.1e-17 and sin(π) = 1.2e-16.
            assert!((r - libm(alpha)).amax() < 2e-16, "α = {alpha}");
        }
        for alpha in [0.3, -1.2, 1.5707963267948968, 2.0, 3.0 * FRAC_PI_2] {
            assert_eq!(dh_rotation(alpha), libm(alpha), "α = {alpha}");
        }
    }

    const ONE: &str = "[[joint]]\ndh = { alpha = 0.0, a = 0.0, d = 0.0 }\nfriction = { coulomb = [1.0, 0.0], viscous = [0.1, 0.0], exponent = [1.0, 0.0] }\n[joint.link]\nmass = 1.0\ncom = [0.1, 0.0, 0.0]\ninertia = [0.01, 0, 0, 0.01, 0, 0.01]\n";

    fn config_err(text: &str) -> (String, String, String) {
        match model_from_toml_str(text, "t.toml") {
            Err(Error::Config { file, field, value, expected }) => {
                assert_eq!(file, "t.toml");
                (field, value, expected)
            }
            other => panic!("expected a ConfigError, got {other:?}"),
        }
    }

    #[test]
    fn the_base_file_loads() {
        model_from_toml_str(ONE, "t.toml").unwrap();
    }

    #[test]
    fn extra_or_missing_array_elements_are_refused_naming_the_field() {
        let (f, v, e) = config_err(&ONE.replace("com = [0.1, 0.0, 0.0]", "com = [0.1, 0.0, 0.0, 7.0]"));
        assert_eq!(f, "joint[0].link.com");
        assert_eq!(v, "[0.1, 0.0, 0.0, 7.0]");
        assert!(e.contains("exactly 3"), "{e}");
        let (f, _, e) = config_err(&ONE.replace("coulomb = [1.0, 0.0]", "coulomb = [1.0, 0.0, 5.0]"));
        assert_eq!(f, "joint[0].friction.coulomb");
        assert!(e.contains("invalid length 3") && e.contains("exactly 2"), "{e}");
        let (f, _, _) = config_err(&format!("gravity = [0, 0, -9.8, 1]\n{ONE}"));
        assert_eq!(f, "gravity");
        let (f, _, _) = config_err(&ONE.replace("inertia = [0.01, 0, 0, 0.01, 0, 0.01]", "inertia = [0.01, 0, 0, 0.01, 0]"));
        assert_eq!(f, "joint[0].link.inertia");
        let (f, _, _) = config_err(&format!("{ONE}[[joint]]\naxis = [0, 0, 1, 0]\n[joint.link]\nmass = 1.0\ninertia = [1,0,0,1,0,1]\n"));
        assert_eq!(f, "joint[1].axis");
    }

    #[test]
    fn non_finite_numbers_are_refused_naming_the_field() {
        for (from, to, field) in [
            ("alpha = 0.0", "alpha = nan", "joint[0].dh.alpha"),
            ("com = [0.1, 0.0, 0.0]", "com = [0.1, inf, 0.0]", "joint[0].link.com[1]"),
            ("mass = 1.0", "mass = -inf", "joint[0].link.mass"),
        ] {
            let (f, v, e) = config_err(&ONE.replace(from, to));
            assert_eq!(f, field);
            assert!(v.contains("NaN") || v.contains("inf"), "{v}");
            assert_eq!(e, "a finite number");
        }
        for head in ["gravity = [0, 0, nan]", "[water]\ncurrent = [inf, 0, 0]"] {
            let (f, _, _) = config_err(&format!("{head}\n{ONE}"));
            assert!(f == "gravity[2]" || f == "water.current[0]", "{f}");
        }
        let rpy = ONE.replace("dh = { alpha = 0.0, a = 0.0, d = 0.0 }", "origin = { xyz = [0, 0, 0], rpy = [0, nan, 0] }");
        assert_eq!(config_err(&rpy).0, "joint[0].origin.rpy[1]");
    }

    #[test]
    fn friction_valid_at_no_temperature_is_refused() {
        // f_c = −1 N·m at every temperature.
        let (f, _, e) = config_err(&ONE.replace("coulomb = [1.0, 0.0]", "coulomb = [-1.0, 0.0]"));
        assert_eq!(f, "joint[0].friction");
        assert!(e.contains("≥ 0"), "{e}");
    }
}

//! Property tests (proptest) of the model parsers: arm files (TOML) and URDF, mutated and
//! generated at random. Allowed: `Ok` with a valid model, or the parser's own error
//! (`Error::Config` / `Error::Urdf`). Refused: a panic, a hang, any other error kind, or a
//! model holding a non-finite number.

use proptest::prelude::*;
use uwarm_core::config::PAPER_ARM_TOML;
use uwarm_core::urdf::{model_from_urdf_str, UrdfOptions};
use uwarm_core::{model_from_toml_str, Error, Model};

fn assert_valid(m: &Model) {
    assert!((1..=12).contains(&m.dof()));
    for l in &m.links {
        assert!(l.mass.is_finite() && l.mass >= 0.0);
        assert!(l.com.iter().chain(l.inertia_com.iter()).all(|v| v.is_finite()));
    }
    for j in &m.joints {
        assert!(j.placement_rotation.iter().chain(j.placement_translation.iter()).chain(j.axis.iter()).all(|v| v.is_finite()));
    }
    assert!(m.gravity.iter().chain(m.current.iter()).all(|v| v.is_finite()));
    let [lo, hi] = m.valid_temperature_range();
    assert!(lo <= hi, "{lo} {hi}");
}

/// A replacement for a number token.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e308".to_string()),
        Just("-1e308".to_string()),
        Just("0".to_string()),
        Just("-0.0".to_string()),
        Just("\"x\"".to_string()),
        Just("[1.0, 2.0]".to_string()),
        (-1e3f64..1e3).prop_map(|v| format!("{v:?}")),
        (-10i64..10).prop_map(|v| v.to_string()),
    ]
}

#[derive(Debug, Clone)]
enum Mutation {
    /// Replace the k-th number-looking token.
    Number(usize, String),
    /// Delete line k.
    DeleteLine(usize),
    /// Duplicate line k.
    DuplicateLine(usize),
    /// Append an element to the k-th array.
    ExtraElement(usize),
    /// Cut the text at a fraction of its length.
    Truncate(f64),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (0usize..400, number()).prop_map(|(k, s)| Mutation::Number(k, s)),
        1 => (0usize..200).prop_map(Mutation::DeleteLine),
        1 => (0usize..200).prop_map(Mutation::DuplicateLine),
        1 => (0usize..80).prop_map(Mutation::ExtraElement),
        1 => (0.0f64..1.0).prop_map(Mutation::Truncate),
    ]
}

fn apply(text: &str, m: &Mutation) -> String {
    match m {
        Mutation::Number(k, s) => {
            // Number tokens: maximal runs of [0-9.eE+-] starting with a digit or '-'.
            let b = text.as_bytes();
            let mut spans = vec![];
            let mut i = 0;
            while i < b.len() {
                let c = b[i];
                let prev_ok = i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
                if prev_ok && (c.is_ascii_digit() || (c == b'-' && i + 1 < b.len() && b[i + 1].is_ascii_digit())) {
                    let s0 = i;
                    i += 1;
                    while i < b.len() && (b[i].is_ascii_digit() || b"._eE+-".contains(&b[i])) {
                        i += 1;
                    }
                    spans.push((s0, i));
                } else {
                    i += 1;
                }
            }
            if spans.is_empty() {
                return text.to_string();
            }
            let (a, z) = spans[k % spans.len()];
            format!("{}{}{}", &text[..a], s, &text[z..])
        }
        Mutation::DeleteLine(k) | Mutation::DuplicateLine(k) => {
            let mut lines: Vec<&str> = text.lines().collect();
            if lines.is_empty() {
                return text.to_string(); // an earlier mutation left nothing to delete or copy
            }
            let k = k % lines.len();
            if matches!(m, Mutation::DeleteLine(_)) {
                lines.remove(k);
            } else {
                lines.insert(k, lines[k]);
            }
            lines.join("\n")
        }
        Mutation::ExtraElement(k) => {
            let closes: Vec<usize> = text.match_indices(']').map(|(i, _)| i).filter(|&i| !text[..i].ends_with(']') && !text[i + 1..].starts_with(']')).collect();
            if closes.is_empty() {
                return text.to_string();
            }
            let i = closes[k % closes.len()];
            format!("{}, 1.5{}", &text[..i], &text[i..])
        }
        Mutation::Truncate(f) => {
            let mut i = (text.len() as f64 * f) as usize;
            while !text.is_char_boundary(i) {
                i -= 1;
            }
            text[..i].to_string()
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_arm_files_parse_or_fail_with_a_config_error(muts in prop::collection::vec(mutation(), 1..4)) {
        let mut text = PAPER_ARM_TOML.to_string();
        for m in &muts {
            text = apply(&text, m);
        }
        match model_from_toml_str(&text, "fuzz.toml") {
            Ok(m) => assert_valid(&m),
            Err(Error::Config { file, .. }) => prop_assert_eq!(file, "fuzz.toml"),
            Err(other) => prop_assert!(false, "unexpected error kind: {other:?}"),
        }
    }
}

/// One generated URDF link/joint soup: random structure, numbers and nesting.
#[derive(Debug, Clone)]
struct Soup {
    links: usize,
    joints: Vec<(usize, usize, u8)>,
    masses: Vec<String>,
    inertia: Vec<String>,
    origin: String,
    nesting: usize,
}

fn soup() -> impl Strategy<Value = Soup> {
    (1usize..7)
        .prop_flat_map(|n| {
            (
                Just(n),
                prop::collection::vec((0..n + 1, 0..n + 1, 0u8..5), 0..9),
                prop::collection::vec(number(), n),
                prop::collection::vec(number(), n),
                number(),
                prop_oneof![3 => Just(0usize), 1 => 0usize..200],
            )
        })
        .prop_map(|(links, joints, masses, inertia, origin, nesting)| Soup { links, joints, masses, inertia, origin, nesting })
}

fn urdf_text(s: &Soup) -> String {
    let mut t = String::from("<robot name='fuzz'>");
    t.push_str(&"<x>".repeat(s.nesting));
    t.push_str(&"</x>".repeat(s.nesting));
    for i in 0..s.links {
        let m = s.masses[i].trim_matches('"');
        let ixx = s.inertia[i].trim_matches('"');
        t.push_str(&format!(
            "<link name='l{i}'><inertial><origin xyz='0 0 0.1'/><mass value='{m}'/><inertia ixx='{ixx}' ixy='0' ixz='0' iyy='0.1' iyz='0' izz='0.1'/></inertial>\
             <collision><geometry><cylinder radius='0.05' length='0.2'/></geometry></collision></link>"
        ));
    }
    for (k, (p, c, ty)) in s.joints.iter().enumerate() {
        let ty = ["revolute", "continuous", "fixed", "prismatic", "revolute"][*ty as usize];
        let o = s.origin.trim_matches('"');
        t.push_str(&format!(
            "<joint name='j{k}' type='{ty}'><parent link='l{p}'/><child link='l{c}'/><origin xyz='{o} 0 0' rpy='0 0.1 0'/>\
             <axis xyz='0 1 0'/><limit lower='-1' upper='1' effort='5' velocity='1'/></joint>"
        ));
    }
    t.push_str("</robot>");
    t
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn generated_urdfs_load_or_fail_with_a_urdf_error(s in soup(), wet in any::<bool>()) {
        let opts = UrdfOptions { water_density: if wet { 1000.0 } else { 0.0 }, link_density: Some(2700.0), cylinders_from_collision: wet, ..UrdfOptions::default() };
        match model_from_urdf_str(&urdf_text(&s), "fuzz.urdf", &opts) {
            Ok(m) => assert_valid(&m),
            Err(Error::Urdf { file, .. }) => prop_assert_eq!(file, "fuzz.urdf"),
            Err(other) => prop_assert!(false, "unexpected error kind: {other:?}"),
        }
    }
}

//! Property test of the case parser: random mutations of a valid case (keys deleted, values of
//! another type, extreme numbers, truncated or garbled text) never panic in parsing, in
//! `Case::problems`, or (for the cases that pass validation and are small) in building the
//! simulation. Every outcome must be a value or an error.

use cmps_core::setup::case::Case;
use cmps_core::scheme::any::AnySimulation;
use proptest::prelude::*;
use proptest::sample::Index;
use toml::Value;

/// Cases per run: enough to hit every kind of mutation at many keys, within a few seconds.
const CASES: u32 = 256;
/// Only cases estimated below this size are built (the property is "no panic", not "fast").
const PARTICLE_CAP: f64 = 20_000.0;
const CELL_CAP: f64 = 1.0e6;
/// Mutations applied to one case.
const MAX_MUTATIONS: usize = 4;

/// A valid case with every section and both region and wall shapes, so that mutations reach
/// every part of the schema.
const VALID: &str = r#"
schema_version = 1
[meta]
name = "fuzz"
[domain]
dimension = 2
min = [-0.2, -0.2]
max = [0.8, 0.8]
periodic = []
[particles]
spacing = 0.05
[fluid]
density = 1000.0
kinematic_viscosity = 1.0e-6
gravity = [0.0, -9.81]
[[fluid.region]]
shape = "box"
min = [0.0, 0.0]
max = [0.2, 0.3]
velocity = [0.1, 0.0]
[[fluid.region]]
shape = "circle"
center = [0.45, 0.4]
radius = 0.1
lattice_offset = [0.25, 0.5]
velocity_gradient = [[0.0, 1.0], [-1.0, 0.0]]
[[wall]]
polyline = [[0.0, 0.6], [0.0, 0.0], [0.6, 0.0], [0.6, 0.6]]
fluid_side = "left"
wall_layers = 1
dummy_layers = 3
[method]
pressure_gradient = "cmps"
viscosity = "strain-based"
radius_number_density = 2.1
radius_gradient = 2.1
radius_laplacian = 3.1
surface_threshold = 0.97
source_relaxation = 0.2
compressibility = 0.45e-9
collision_distance = 0.5
[time]
end = 0.01
courant = 0.2
dt_max = 1.0e-3
dt_min = 1.0e-9
[solver]
tolerance = 1.0e-9
max_iterations = 200
on_failure = "warn"
[output]
interval = 0.01
checkpoint_interval = 0.0
"#;

#[derive(Clone, Debug)]
enum Mutation {
    /// Removes the node at the chosen path (a key, a table, an array item).
    Delete(Index),
    /// Replaces the chosen node with a value of some type.
    Replace(Index, Value),
    /// Replaces the chosen number (of the numbers in the case) with another of its kind.
    Number(Index, f64, i64),
    /// Cuts the text at a fraction of its length (applied last).
    Truncate(f64),
    /// Inserts bytes at a fraction of the text (applied last).
    Insert(f64, String),
}

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(-1.0),
        Just(1e300),
        Just(-1e300),
        Just(1e-300),
        Just(f64::MIN_POSITIVE),
        Just(5e-324),
        any::<f64>(),
        -10.0..10.0f64,
        1e-4..1.0f64,
    ]
}

fn value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        number().prop_map(Value::Float),
        prop_oneof![Just(0i64), Just(-1), Just(1), Just(i64::MAX), Just(i64::MIN), any::<i64>()].prop_map(Value::Integer),
        any::<bool>().prop_map(Value::Boolean),
        prop_oneof![Just("box".to_string()), Just("circle".into()), Just("".into()), Just("x".into()), "[a-z]{0,8}"]
            .prop_map(Value::String),
    ];
    leaf.prop_recursive(2, 8, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
            prop::collection::vec(("[a-z]{1,6}", inner), 0..3).prop_map(|kv| Value::Table(kv.into_iter().collect())),
        ]
    })
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let integer = prop_oneof![4 => 0..10i64, 1 => Just(1_000_000_000_000i64), 1 => Just(-1), 1 => Just(i64::MAX), 1 => any::<i64>()];
    prop_oneof![
        2 => any::<Index>().prop_map(Mutation::Delete),
        2 => (any::<Index>(), value()).prop_map(|(i, v)| Mutation::Replace(i, v)),
        8 => (any::<Index>(), number(), integer).prop_map(|(i, x, n)| Mutation::Number(i, x, n)),
        1 => (0.0..1.0f64).prop_map(Mutation::Truncate),
        1 => (0.0..1.0f64, prop_oneof![Just("[".to_string()), Just("\"".into()), Just("=".into()), Just("\n[[wall]]\n".into()), ".{0,6}"])
            .prop_map(|(at, s)| Mutation::Insert(at, s)),
    ]
}

#[derive(Clone, Debug)]
enum Step {
    Key(String),
    Item(usize),
}

/// Every node of the tree, as paths from the root.
fn paths(value: &Value, prefix: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    match value {
        Value::Table(t) => {
            for (k, v) in t {
                prefix.push(Step::Key(k.clone()));
                out.push(prefix.clone());
                paths(v, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                prefix.push(Step::Item(i));
                out.push(prefix.clone());
                paths(v, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

/// Applies `change` to the node at `path` (the last step is resolved in its parent).
fn edit(root: &mut Value, path: &[Step], change: &dyn Fn(&mut Value, &Step)) {
    let Some((last, parents)) = path.split_last() else { return };
    let mut node = root;
    for step in parents {
        node = match (node, step) {
            (Value::Table(t), Step::Key(k)) => match t.get_mut(k) {
                Some(v) => v,
                None => return,
            },
            (Value::Array(a), Step::Item(i)) => match a.get_mut(*i) {
                Some(v) => v,
                None => return,
            },
            _ => return,
        };
    }
    change(node, last);
}

fn get<'a>(root: &'a Value, path: &[Step]) -> Option<&'a Value> {
    path.iter().try_fold(root, |node, step| match (node, step) {
        (Value::Table(t), Step::Key(k)) => t.get(k),
        (Value::Array(a), Step::Item(i)) => a.get(*i),
        _ => None,
    })
}

fn mutate(mutations: &[Mutation]) -> String {
    let mut root = Value::Table(VALID.parse::<toml::Table>().expect("the valid case parses"));
    let mut text_edits = Vec::new();
    for m in mutations {
        let mut all = Vec::new();
        paths(&root, &mut Vec::new(), &mut all);
        match m {
            Mutation::Delete(i) if !all.is_empty() => edit(&mut root, &all[i.index(all.len())], &|parent, last| match (parent, last) {
                (Value::Table(t), Step::Key(k)) => {
                    t.remove(k);
                }
                (Value::Array(a), Step::Item(i)) if *i < a.len() => {
                    a.remove(*i);
                }
                _ => {}
            }),
            Mutation::Replace(i, v) if !all.is_empty() => edit(&mut root, &all[i.index(all.len())], &|parent, last| match (parent, last) {
                (Value::Table(t), Step::Key(k)) => {
                    t.insert(k.clone(), v.clone());
                }
                (Value::Array(a), Step::Item(i)) if *i < a.len() => a[*i] = v.clone(),
                _ => {}
            }),
            Mutation::Number(i, x, n) => {
                let numbers: Vec<&Vec<Step>> = all.iter().filter(|p| matches!(get(&root, p), Some(Value::Float(_) | Value::Integer(_)))).collect();
                if !numbers.is_empty() {
                    let path = numbers[i.index(numbers.len())].clone();
                    edit(&mut root, &path, &|parent, last| {
                        let slot = match (parent, last) {
                            (Value::Table(t), Step::Key(k)) => t.get_mut(k),
                            (Value::Array(a), Step::Item(i)) => a.get_mut(*i),
                            _ => None,
                        };
                        match slot {
                            Some(v @ Value::Float(_)) => *v = Value::Float(*x),
                            Some(v @ Value::Integer(_)) => *v = Value::Integer(*n),
                            _ => {}
                        }
                    });
                }
            }
            Mutation::Truncate(_) | Mutation::Insert(..) => text_edits.push(m.clone()),
            _ => {}
        }
    }
    // NaN and infinities have TOML spellings (nan, inf), so the tree always serialises.
    let mut text = toml::to_string(&root).unwrap_or_else(|_| VALID.to_string());
    for m in text_edits {
        let at = |f: f64, text: &str| {
            let mut i = ((text.len() as f64) * f) as usize;
            while i < text.len() && !text.is_char_boundary(i) {
                i += 1;
            }
            i.min(text.len())
        };
        match m {
            Mutation::Truncate(f) => text.truncate(at(f, &text)),
            Mutation::Insert(f, s) => {
                let i = at(f, &text);
                text.insert_str(i, &s);
            }
            _ => {}
        }
    }
    text
}

proptest! {
    #![proptest_config(ProptestConfig { cases: CASES, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn no_mutation_of_a_case_panics(mutations in prop::collection::vec(mutation(), 1..=MAX_MUTATIONS)) {
        let text = mutate(&mutations);
        let Ok(case) = Case::parse_unchecked(&text, &[]) else { return Ok(()) };
        let problems = case.problems();
        for p in &problems {
            prop_assert!(!p.key.is_empty() && !p.message.is_empty(), "{p:?}");
        }
        if problems.is_empty() {
            let size = case.estimate_size();
            if size.particles <= PARTICLE_CAP && size.cells <= CELL_CAP {
                // Either a simulation or an error (particles outside the domain, no fluid left).
                let _ = AnySimulation::new(&case);
            }
        }
    }
}

#[test]
fn the_unmutated_case_is_valid_and_builds() {
    let case = Case::from_toml_str(VALID).unwrap();
    assert!(case.problems().is_empty());
    AnySimulation::new(&case).unwrap();
    assert!(mutate(&[]).parse::<toml::Table>().is_ok());
}

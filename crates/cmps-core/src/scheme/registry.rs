//! Every operator a case can name, by the stage it fills: adding an operator is its own file
//! under `operators/` and one line here.
//!
//! An entry knows the operator's name, its parameters' defaults (which are also the `[method]`
//! keys it owns), how to check them and how to build it. The case's validation asks the registry
//! which names and keys exist ([`problems`]), and the case as run lists the defaults of the
//! chosen operators ([`fill_defaults`]).

use serde::de::DeserializeOwned;

use super::operators::{
    Cmps, Collision, CollisionGuard, Context, Corrected, DynamicStabilisation, ErrorCompensatingSource, FickianShifting, HigherOrderSource,
    Laplacian, Mps, NoCollision, NoShifting, NoViscosity, Operator, PpeSource, PressureGradient, Shifting, StandardSource, StrainBased,
    Viscosity,
};
use crate::setup::case::{Method, Problem};

/// What is wrong with an operator's parameters among `[method]`'s, as (key, message).
type Problems = fn(&toml::Table) -> Vec<(String, String)>;

/// Builds an operator from `[method]`'s parameters.
type Build<T> = Box<dyn Fn(&toml::Table, &Context) -> Box<T>>;

/// One operator of a stage, producing a `Box<T>`.
pub struct Entry<T: ?Sized> {
    pub name: &'static str,
    /// Its parameters' defaults, keyed as in `[method]`.
    pub defaults: fn() -> toml::Table,
    /// What is wrong with its parameters among `parameters`, as (key in `[method]`, message).
    problems: Problems,
    build: Build<T>,
}

impl<T: ?Sized + 'static> Entry<T> {
    /// The entry of operator `O`, boxed as `T` by `boxed`.
    fn of<O: Operator + 'static, const D: usize>(boxed: fn(O) -> Box<T>) -> Self {
        Entry {
            name: O::NAME,
            defaults: defaults_of::<O>,
            problems: |parameters| match parse::<O::Parameters>(parameters, &defaults_of::<O>()) {
                Ok(p) => O::problems(&p).into_iter().map(|(key, message)| (key.to_string(), message)).collect(),
                Err(problem) => vec![problem],
            },
            build: Box::new(move |parameters, context| {
                boxed(O::new::<D>(parse(parameters, &defaults_of::<O>()).unwrap_or_default(), context))
            }),
        }
    }

    /// Builds the operator from the `[method]` parameters (checked by [`problems`] first; a
    /// parameter that does not parse gives the defaults).
    pub fn build(&self, parameters: &toml::Table, context: &Context) -> Box<T> {
        (self.build)(parameters, context)
    }
}

fn defaults_of<O: Operator>() -> toml::Table {
    toml::Table::try_from(O::Parameters::default()).unwrap_or_default()
}

/// The operator's parameters from the keys of `parameters` that it owns (those of `defaults`),
/// one key at a time, so that a bad value names its key.
fn parse<P: DeserializeOwned>(parameters: &toml::Table, defaults: &toml::Table) -> Result<P, (String, String)> {
    let mut own = toml::Table::new();
    for key in defaults.keys() {
        if let Some(value) = parameters.get(key) {
            let single: toml::Table = [(key.clone(), value.clone())].into_iter().collect();
            toml::Value::Table(single).try_into::<P>().map_err(|e| (key.clone(), e.to_string().lines().next().unwrap_or_default().to_string()))?;
            own.insert(key.clone(), value.clone());
        }
    }
    toml::Value::Table(own).try_into::<P>().map_err(|e| (String::new(), e.to_string()))
}

/// The pressure gradients: `method.pressure_gradient`.
pub fn pressure_gradients<const D: usize>() -> Vec<Entry<dyn PressureGradient<D>>> {
    vec![Entry::of::<Mps, D>(|o| Box::new(o)), Entry::of::<Cmps, D>(|o| Box::new(o)), Entry::of::<Corrected, D>(|o| Box::new(o))]
}

/// The viscous terms: `method.viscosity`.
pub fn viscosities<const D: usize>() -> Vec<Entry<dyn Viscosity<D>>> {
    vec![
        Entry::of::<Laplacian, D>(|o| Box::new(o)),
        Entry::of::<StrainBased, D>(|o| Box::new(o)),
        Entry::of::<NoViscosity, D>(|o| Box::new(o)),
    ]
}

/// The PPE sources: `method.source`.
pub fn sources<const D: usize>() -> Vec<Entry<dyn PpeSource<D>>> {
    vec![
        Entry::of::<StandardSource, D>(|o| Box::new(o)),
        Entry::of::<HigherOrderSource, D>(|o| Box::new(o)),
        Entry::of::<super::operators::mixed_source::MixedSource, D>(|o| Box::new(o)),
        Entry::of::<ErrorCompensatingSource, D>(|o| Box::new(o)),
        Entry::of::<super::operators::DivergenceSource, D>(|o| Box::new(o)),
    ]
}

/// The collision stages: `method.collision`.
pub fn collisions<const D: usize>() -> Vec<Entry<dyn Collision<D>>> {
    vec![
        Entry::of::<CollisionGuard, D>(|o| Box::new(o)),
        Entry::of::<DynamicStabilisation, D>(|o| Box::new(o)),
        Entry::of::<NoCollision, D>(|o| Box::new(o)),
    ]
}

/// The shifting stages: `method.shifting`.
pub fn shiftings<const D: usize>() -> Vec<Entry<dyn Shifting<D>>> {
    vec![Entry::of::<NoShifting, D>(|o| Box::new(o)), Entry::of::<FickianShifting, D>(|o| Box::new(o))]
}

/// The names, defaults and checks of one stage, without its dimension.
struct Stage {
    key: &'static str,
    chosen: String,
    /// (name, defaults, problems) of each operator.
    operators: Vec<(&'static str, toml::Table, Problems)>,
}

fn stage<T: ?Sized>(key: &'static str, chosen: &str, entries: Vec<Entry<T>>) -> Stage {
    Stage { key, chosen: chosen.to_string(), operators: entries.iter().map(|e| (e.name, (e.defaults)(), e.problems)).collect() }
}

/// Every stage of `method` (the registry does not depend on the dimension: 2D stands for both).
fn stages(method: &Method) -> [Stage; 5] {
    [
        stage("pressure_gradient", &method.pressure_gradient, pressure_gradients::<2>()),
        stage("viscosity", &method.viscosity, viscosities::<2>()),
        stage("source", &method.source, sources::<2>()),
        stage("collision", &method.collision, collisions::<2>()),
        stage("shifting", &method.shifting, shiftings::<2>()),
    ]
}

/// Finds the entry named `name` of a stage (validated by [`problems`]).
pub fn find<'a, T: ?Sized>(entries: &'a [Entry<T>], name: &str) -> Option<&'a Entry<T>> {
    entries.iter().find(|e| e.name == name)
}

/// `a`, `` `a` or `b` ``, `` `a`, `b` or `c` ``.
fn alternatives(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
    match quoted.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

/// Every problem of `[method]`'s operators: unknown names, keys that no operator takes, and the
/// chosen operators' parameter problems.
pub fn problems(method: &Method) -> Vec<Problem> {
    let mut problems = Vec::new();
    let stages = stages(method);
    for stage in &stages {
        let names: Vec<&str> = stage.operators.iter().map(|o| o.0).collect();
        match stage.operators.iter().find(|o| o.0 == stage.chosen) {
            None => problems.push(Problem {
                key: format!("method.{}", stage.key),
                message: format!("unknown variant `{}`, expected {}", stage.chosen, alternatives(&names)),
            }),
            Some((_, _, check)) => problems.extend(
                check(&method.parameters).into_iter().map(|(key, message)| Problem { key: format!("method.{key}"), message }),
            ),
        }
    }
    for key in method.parameters.keys() {
        if !stages.iter().flat_map(|s| &s.operators).any(|o| o.1.contains_key(key)) {
            problems.push(Problem { key: format!("method.{key}"), message: "unknown key: neither a [method] key nor a parameter of any operator".into() });
        }
    }
    let gradients: Vec<&str> = stages[0].operators.iter().map(|o| o.0).collect();
    if let crate::setup::case::GradientRadius::PerGradient(radii) = &method.radius_gradient {
        for name in radii.keys().filter(|n| !gradients.contains(&n.as_str())) {
            problems.push(Problem {
                key: format!("method.radius_gradient.{name}"),
                message: format!("`{name}` is not a pressure gradient ({}): a number, or a table {{ mps = R, cmps = R }} (radii × l0)", alternatives(&gradients)),
            });
        }
        if gradients.contains(&method.pressure_gradient.as_str()) && !radii.contains_key(&method.pressure_gradient) {
            problems.push(Problem {
                key: "method.radius_gradient".into(),
                message: format!("has no radius for the chosen gradient `{}`", method.pressure_gradient),
            });
        }
    }
    problems
}

/// Writes the defaults of the chosen operators' parameters into `method.parameters` where the
/// case does not set them, so that the case as run lists every value used.
pub fn fill_defaults(method: &mut Method) {
    for stage in stages(method) {
        if let Some((_, defaults, _)) = stage.operators.iter().find(|o| o.0 == stage.chosen) {
            for (key, value) in defaults {
                method.parameters.entry(key.clone()).or_insert_with(|| value.clone());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Names are unique within a stage, and a key that two operators take has one default
    /// (so the case as run does not depend on which of them filled it).
    #[test]
    fn names_are_unique_and_shared_keys_agree() {
        for stage in stages(&Method::default()) {
            let mut names: Vec<&str> = stage.operators.iter().map(|o| o.0).collect();
            names.sort();
            names.dedup();
            assert_eq!(names.len(), stage.operators.len(), "{}: a name is registered twice", stage.key);
        }
        let every: Vec<(&str, toml::Table)> = stages(&Method::default()).into_iter().flat_map(|s| s.operators).map(|o| (o.0, o.1)).collect();
        for (a, defaults_a) in &every {
            for (b, defaults_b) in &every {
                for (key, value) in defaults_a {
                    if let Some(other) = defaults_b.get(key) {
                        assert_eq!(value, other, "`{key}` defaults differently in `{a}` and `{b}`");
                    }
                }
            }
        }
    }

    #[test]
    fn a_default_method_has_no_problems_and_lists_its_parameters() {
        let mut method = Method::default();
        fill_defaults(&mut method);
        assert!(problems(&method).is_empty(), "{:?}", problems(&method));
        for key in ["source_relaxation", "collision_distance", "collision_restitution"] {
            assert!(method.parameters.contains_key(key), "{key} missing from {:?}", method.parameters);
        }
        assert!(!method.parameters.contains_key("cmps_reference"), "the parameters of operators not chosen are not filled");
    }
}

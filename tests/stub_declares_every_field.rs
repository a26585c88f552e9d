//! The Python stub cannot drift from the field list: `cmps.Simulation` in
//! `crates/cmps-py/python/cmps/__init__.pyi` declares a property for every particle field, under
//! the field's Python name, with the array type its element gives.

use cmps_core::model::fields::{Element, FIELDS};

/// The stub's `Simulation` class: from its `class` line to the next top-level statement.
fn simulation_class(stub: &str) -> &str {
    let start = stub.find("\nclass Simulation:").expect("the stub has no `class Simulation:`");
    let body = &stub[start + 1..];
    let end = body[1..].find("\nclass ").or_else(|| body[1..].find("\n__all__")).map_or(body.len(), |i| i + 1);
    &body[..end]
}

#[test]
fn the_stub_declares_every_particle_field() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/crates/cmps-py/python/cmps/__init__.pyi");
    let stub = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let class = simulation_class(&stub);
    let missing: Vec<String> = FIELDS
        .iter()
        .map(|field| {
            let dtype = match field.element {
                Element::Vector | Element::Scalar => "np.float64",
                Element::Code => "np.uint8",
                Element::Flag => "np.bool_",
            };
            format!("    @property\n    def {}(self) -> npt.NDArray[{dtype}]:", field.python)
        })
        .filter(|declaration| !class.contains(declaration.as_str()))
        .collect();
    assert!(missing.is_empty(), "{path}: class Simulation lacks\n{}", missing.join("\n"));
}

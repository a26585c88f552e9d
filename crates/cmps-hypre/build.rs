//! Links the system's hypre when the `hypre` feature is on.
fn main() {
    if std::env::var_os("CARGO_FEATURE_HYPRE").is_some() {
        println!("cargo::rustc-link-lib=HYPRE");
    }
}

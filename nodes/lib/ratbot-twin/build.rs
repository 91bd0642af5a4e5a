//! With the `mujoco` feature: put the MuJoCo library's folder into the rpath of this
//! crate's tests and examples, and say how to get the library when it is missing.
//! (`cargo::rustc-link-arg` reaches only this package's own targets; the binaries that use
//! the twin carry the same few lines.)
fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_none() {
        return;
    }
    let Some(dir) = std::env::var_os("MUJOCO_DYNAMIC_LINK_DIR") else {
        println!(
            "cargo::error=MUJOCO_DYNAMIC_LINK_DIR is not set (the repository's .cargo/config.toml sets it): build from the repository"
        );
        return;
    };
    let dir = std::path::PathBuf::from(dir);
    if !dir.join("libmujoco.so").exists() {
        println!(
            "cargo::error=no MuJoCo library at {}: run launch-scripts/fetch-mujoco.sh (takes libmujoco.so.3.17.0 from the mujoco==3.17.0 wheel on PyPI), or build without the `mujoco` feature",
            dir.display()
        );
        return;
    }
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", dir.display());
}

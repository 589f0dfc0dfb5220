fn main() {
    lalrpop::Configuration::new()
        .set_in_dir("grammar")
        .set_out_dir(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"))
        .process()
        .expect("grammar/bgl.lalrpop must compile");
    println!("cargo:rerun-if-changed=grammar");
    sundials_libraries();
}

/// Where sundials-sys left the static SUNDIALS libraries it built: an FMU for
/// co-simulation links CVODE from them (see src/export/fmu.rs). Its build script runs
/// before this one (it `links` sundials), in a sibling folder of this one's.
fn sundials_libraries() {
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let build = out
        .parent()
        .and_then(|p| p.parent())
        .expect("OUT_DIR is target/PROFILE/build/bgl-HASH/out");
    let newest = std::fs::read_dir(build)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("sundials-sys-"))
        .map(|e| e.path().join("out/lib"))
        .filter(|lib| lib.join("libsundials_cvode.a").exists())
        .max_by_key(|lib| {
            std::fs::metadata(lib.join("libsundials_cvode.a"))
                .and_then(|m| m.modified())
                .ok()
        })
        .expect("sundials-sys builds the static SUNDIALS libraries first");
    println!("cargo:rustc-env=BGL_SUNDIALS_LIB={}", newest.display());
}

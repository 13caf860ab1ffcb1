//! Every binary, test and example that links lnt-gym runs an embedded interpreter: it must find
//! the libpython that PyO3 linked even where that is not on the loader's path (a pyenv build,
//! say), so its directory goes into their run path. A link argument reaches only the targets of
//! the package whose build script gives it, so each package that links lnt-gym names this file
//! as its `build` script.

fn main() {
    if let Some(dir) = pyo3_build_config::get().lib_dir() {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}

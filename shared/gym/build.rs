//! The tests of this crate run an embedded interpreter: they must find the libpython that PyO3
//! linked even where it is not on the loader's path (a pyenv build, say), so its directory goes
//! into their run path.

fn main() {
    if let Some(dir) = pyo3_build_config::get().lib_dir() {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}

//! `pita`: the command-line shell over the library; in the browser build, the app's entry
//! point.

#[cfg(not(target_arch = "wasm32"))]
mod cli;

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    cli::main()
}

#[cfg(all(target_arch = "wasm32", feature = "gui"))]
fn main() {
    pita::app::web::start();
}

/// The browser build without the app has nothing to run (the library is what it is for).
#[cfg(all(target_arch = "wasm32", not(feature = "gui")))]
fn main() {}

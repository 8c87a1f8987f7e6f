//! `pita`: the command-line shell over the library.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}

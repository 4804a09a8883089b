//! `pinpoint`: see `pinpoint --help`.

fn main() -> std::process::ExitCode {
    pinpoint::cli::main()
}

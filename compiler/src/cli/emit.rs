//! `descent emit FILE [--mission NAME] --out DIR`: a standalone Rust solver crate. This build
//! checks the file and selects the mission; code generation arrives with later work.

use std::path::PathBuf;

use super::{check_or_report, input_error, print_error, select_mission, EXIT_SOLVER};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mission file.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Which mission of the file (may be left out when the file holds one).
    #[arg(long, value_name = "NAME")]
    pub mission: Option<String>,
    /// Directory to write the crate into (Cargo.toml, src/lib.rs, README.md).
    #[arg(long, value_name = "DIR", required = true)]
    pub out: PathBuf,
}

pub fn run(args: Args) -> u8 {
    let mut result = match check_or_report(&args.file, false) {
        Ok(r) => r,
        Err(code) => return code,
    };
    let Some(program) = result.program.as_ref() else {
        return input_error(&result.sources, &result.diagnostics, false, None);
    };
    let mission = match select_mission(
        program,
        args.mission.as_deref(),
        &args.file,
        &mut result.sources,
    ) {
        Ok(i) => &program.missions[i],
        Err(d) => return input_error(&result.sources, &[d], false, None),
    };
    print_error(format!(
        "mission `{}` checks, but emitting a solver crate (to `{}`) arrives with later work",
        mission.name,
        args.out.display()
    ));
    EXIT_SOLVER
}

//! `descent check FILE… [--format human|json]`: exit 0 when no file has errors (warnings do
//! not fail), 1 otherwise. Besides the checker's diagnostics, every mission is analyzed as
//! `descent solve` would before solving (the method, E04xx, E05xx: `compiler::check::analyze`). A file that cannot be read is an E0204 diagnostic like any other,
//! so `--format json` lists it; output that cannot be written is exit 1.

use std::io::Write;
use std::path::PathBuf;

use compiler::render;

use super::{
    check_file, print_diagnostics, unique_paths, write_stdout, Format, EXIT_INPUT, EXIT_OK,
};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Mission files to check (their imports are checked with them).
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// `human`: rendered on stderr; `json`: one array of diagnostics on stdout.
    #[arg(long, value_enum, default_value_t = Format::Human)]
    pub format: Format,
    /// Say, for every mission, which convexification `descent solve` will use and why.
    #[arg(long)]
    pub explain_method: bool,
}

pub fn run(args: Args) -> u8 {
    let mut failed = false;
    let mut json = Vec::new();
    let mut all = Vec::new();
    for path in unique_paths(&args.files) {
        let mut result = check_file(path);
        let analyses = compiler::check::analyze(&mut result);
        failed |= result.diagnostics.iter().any(|d| d.is_error());
        match args.format {
            Format::Human => print_diagnostics(&result.sources, &result.diagnostics),
            Format::Json => json.extend(render::json_diagnostics(
                &result.sources,
                &result.diagnostics,
            )),
        }
        if args.explain_method {
            let missions = analyses
                .iter()
                .zip(result.program.iter().flat_map(|p| &p.missions));
            for (analysis, mission) in missions {
                let choice = &analysis.choice;
                let _ = writeln!(
                    std::io::stderr(),
                    "mission {}: {} ({}): {}",
                    mission.name,
                    compiler::check::method_words(choice.method),
                    if choice.explicit {
                        "as the file says"
                    } else {
                        "auto"
                    },
                    choice.reason
                );
            }
        }
        all.extend(result.diagnostics);
    }
    let code = if failed { EXIT_INPUT } else { EXIT_OK };
    match args.format {
        Format::Human => {
            if let Some(summary) = render::summary(&all) {
                let _ = writeln!(std::io::stderr(), "{summary}");
            }
            code
        }
        Format::Json => {
            let mut text = serde_json::to_string_pretty(&json).unwrap_or_else(|_| "[]".into());
            text.push('\n');
            match write_stdout(&text) {
                Ok(()) => code,
                Err(e) => e.exit_code(code),
            }
        }
    }
}

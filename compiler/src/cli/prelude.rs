//! `descent prelude`: prints the built-in prelude, the `.descent` source the checker reads as
//! file 0 (models `point_mass` and `rigid_body`, `g0`, `glide_slope`, `pointing`, `tilt`,
//! `gimbal`).

use super::{write_stdout, EXIT_OK};

pub fn run() -> u8 {
    match write_stdout(compiler::prelude::prelude_source()) {
        Ok(()) => EXIT_OK,
        Err(e) => e.exit_code(EXIT_OK),
    }
}

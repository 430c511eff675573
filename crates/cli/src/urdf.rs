//! `ftw urdf`: a robot file as a URDF serial chain (ftw-spec's export).

use crate::shared::{shown, write};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `ftw urdf`.
#[derive(Debug, clap::Args)]
pub struct UrdfArgs {
    /// The robot file (TOML, or JSON by extension or content).
    #[arg(value_name = "ROBOT.toml")]
    robot: PathBuf,
    /// Write the URDF to this file (default: standard output).
    #[arg(short, long, value_name = "OUT.urdf")]
    out: Option<PathBuf>,
}

/// Runs `ftw urdf`.
pub fn run(args: &UrdfArgs) -> anyhow::Result<()> {
    let file = ftw_spec::load_file(&args.robot)?;
    let spec = file
        .validate()
        .map_err(|e| e.in_file(&shown(&args.robot)))?;
    let stem = args
        .robot
        .file_stem()
        .map_or_else(|| shown(&args.robot), |s| s.to_string_lossy().into_owned());
    let doc = ftw_spec::to_urdf_spec(&spec, &file, spec.name_or(&stem));
    match &args.out {
        Some(path) => write(path, doc),
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(doc.as_bytes())?;
            out.flush()?;
            Ok(())
        }
    }
}

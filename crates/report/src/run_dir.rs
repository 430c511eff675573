//! A design's output directory as `ftw design --out DIR` and
//! `ftw.design(out=DIR)` keep it ([`RunDir`]), so that an interrupted run
//! can be continued (`ftw design --resume DIR`, `ftw.design(resume=DIR)`)
//! to the result an uninterrupted one gives:
//!
//! - `job.toml` (or `job.json`): the job's copy, made at the start, so a
//!   resume runs the same job wherever the original went;
//! - `state.json`: the last finished generation, written after every
//!   generation through a temporary file and a rename (a kill never leaves
//!   half of one), each `f64` in its shortest exact form;
//! - at the end, the result files ([`crate::DesignFiles::write_to`]).

use ftw_designer::GenerationState;
use ftw_spec::Format;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The file names a job's copy may have.
const JOB_COPIES: [&str; 2] = ["job.toml", "job.json"];

/// The name of the saved generation.
const STATE: &str = "state.json";

/// Files of a design's directory that only a run leaves there: any of them
/// without a copy of the same job marks another job's result.
const RUN_FILES: [&str; 5] = ["job.toml", "job.json", STATE, "result.json", "best.toml"];

/// Why a run directory cannot be used; the message names the file.
#[derive(Debug, Error)]
pub enum RunDirError {
    /// The directory or a file in it cannot be written.
    #[error("cannot write {}: {error}", .path.display())]
    Write {
        /// The directory or file.
        path: PathBuf,
        /// What the system said.
        error: std::io::Error,
    },
    /// The directory holds no job copy.
    #[error("{} has no job.toml or job.json (not a ftw design output directory)", .0.display())]
    NoJob(PathBuf),
    /// No generation was saved (or it cannot be read).
    #[error("cannot read {} (no generation finished yet?): {error}", .path.display())]
    NoState {
        /// The state file.
        path: PathBuf,
        /// What the system said.
        error: std::io::Error,
    },
    /// The directory holds another job's run or result.
    #[error("{} holds another job's result ({} is not this job's); choose another directory, \
             or --force to overwrite it (--resume DIR continues the run that is there)",
            .dir.display(), .found)]
    OtherJob {
        /// The directory.
        dir: PathBuf,
        /// The first file found that belongs to the other job.
        found: &'static str,
    },
    /// The saved generation does not parse.
    #[error("{} is not a generation state: {error}", .path.display())]
    BadState {
        /// The state file.
        path: PathBuf,
        /// What the parser said.
        error: serde_json::Error,
    },
}

/// A design's output directory.
#[derive(Debug, Clone)]
pub struct RunDir {
    dir: PathBuf,
    job: PathBuf,
}

impl RunDir {
    /// Starts a run in `dir` (created if missing) of the job whose file
    /// text is `job` in `format`: writes the job's copy and removes the
    /// state of an earlier run.
    pub fn start(dir: &Path, job: &str, format: Format) -> Result<RunDir, RunDirError> {
        let write = |path: &Path| {
            let path = path.to_path_buf();
            move |error| RunDirError::Write { path, error }
        };
        std::fs::create_dir_all(dir).map_err(write(dir))?;
        let copy = dir.join(match format {
            Format::Json => JOB_COPIES[1],
            Format::Toml => JOB_COPIES[0],
        });
        std::fs::write(&copy, job).map_err(write(&copy))?;
        for other in JOB_COPIES
            .iter()
            .map(|n| dir.join(n))
            .filter(|p| *p != copy)
        {
            let _ = std::fs::remove_file(other);
        }
        let _ = std::fs::remove_file(dir.join(STATE));
        Ok(RunDir {
            dir: dir.to_path_buf(),
            job: copy,
        })
    }

    /// Checks that starting the job whose file text is `job` in `dir` would
    /// overwrite no other job's run or result: `dir` is missing, holds none
    /// of a run's files, or holds a copy of this very job (a run of the
    /// same job gives the same result, so it may be repeated there).
    pub fn check_free(dir: &Path, job: &str) -> Result<(), RunDirError> {
        let same_job = JOB_COPIES
            .iter()
            .any(|n| std::fs::read_to_string(dir.join(n)).is_ok_and(|t| t == job));
        if same_job {
            return Ok(());
        }
        match RUN_FILES.iter().find(|n| dir.join(n).exists()) {
            Some(found) => Err(RunDirError::OtherJob {
                dir: dir.to_path_buf(),
                found,
            }),
            None => Ok(()),
        }
    }

    /// The run in `dir`, to be continued: the directory must hold a job
    /// copy.
    pub fn open(dir: &Path) -> Result<RunDir, RunDirError> {
        let job = JOB_COPIES
            .iter()
            .map(|n| dir.join(n))
            .find(|p| p.is_file())
            .ok_or_else(|| RunDirError::NoJob(dir.to_path_buf()))?;
        Ok(RunDir {
            dir: dir.to_path_buf(),
            job,
        })
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The job's copy.
    pub fn job_file(&self) -> &Path {
        &self.job
    }

    /// The last saved generation.
    pub fn load_state(&self) -> Result<GenerationState, RunDirError> {
        let path = self.dir.join(STATE);
        let text = std::fs::read_to_string(&path).map_err(|error| RunDirError::NoState {
            path: path.clone(),
            error,
        })?;
        serde_json::from_str(&text).map_err(|error| RunDirError::BadState { path, error })
    }

    /// Saves a finished generation, in place of the one before.
    pub fn save_state(&self, state: &GenerationState) -> Result<(), RunDirError> {
        let path = self.dir.join(STATE);
        let tmp = path.with_extension("tmp");
        // Only numbers, vectors and structs: always serializable.
        let text = serde_json::to_string(state).expect("a generation state serializes");
        let write = |path: &Path| {
            let path = path.to_path_buf();
            move |error| RunDirError::Write { path, error }
        };
        std::fs::write(&tmp, text).map_err(write(&tmp))?;
        std::fs::rename(&tmp, &path).map_err(write(&path))
    }
}

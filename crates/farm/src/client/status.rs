//! What the coordinator answers, typed: a job's status ([`JobStatus`]), the
//! events of a watched job ([`JobEvent`]), a finished job's files
//! ([`JobResult`]) and the sizes of one evaluation ([`Evaluated`]). The
//! wire's numbers for states become [`JobState`], so no front end reads a
//! protobuf.

use crate::convert::job_state_from_proto;
use crate::job_state::JobState;
use crate::proto;

/// A job as the coordinator reports it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JobStatus {
    /// The job id (`job-N`).
    pub id: String,
    /// The job's name (from its spec), or empty.
    pub name: String,
    /// Its state (`None` for one this version does not know).
    pub state: Option<JobState>,
    /// The job seed.
    pub seed: u64,
    /// Finished generations.
    pub generations_done: u64,
    /// The configured maximum number of generations.
    pub max_generations: u64,
    /// The search's best fitness so far, at the job's own fidelity.
    pub best_fitness: f64,
    /// The error of a failed job.
    pub error: String,
    /// Unix seconds.
    pub created_unix: i64,
    /// Unix seconds.
    pub updated_unix: i64,
    /// Evaluations stored for the job.
    pub evaluations: u64,
    /// The design's ratio at the verification fidelity, once it succeeded
    /// (result.json `ratio`).
    pub ratio: Option<f64>,
    /// That fidelity as text.
    pub verification: String,
    /// The running job's phase; empty otherwise.
    pub phase: String,
    /// While it runs, once a generation finished: the whole job's time
    /// left, as of the answer.
    pub time_left: Option<ftw_report::Eta>,
}

impl JobStatus {
    /// The state as the clients print it: [`JobState::name`], or `unknown`.
    pub fn state_name(&self) -> &'static str {
        self.state.map_or("unknown", JobState::name)
    }

    /// True once the job ended (succeeded, failed or cancelled).
    pub fn is_final(&self) -> bool {
        self.state.is_some_and(JobState::is_final)
    }
}

impl From<proto::Job> for JobStatus {
    fn from(j: proto::Job) -> JobStatus {
        JobStatus {
            state: job_state_from_proto(j.state),
            id: j.id,
            name: j.name,
            seed: j.seed,
            generations_done: j.generations_done,
            max_generations: j.max_generations,
            best_fitness: j.best_fitness,
            error: j.error,
            created_unix: j.created_unix,
            updated_unix: j.updated_unix,
            evaluations: j.evaluations,
            ratio: j.ratio,
            verification: j.verification,
            phase: j.phase,
            time_left: j.time_left.map(eta),
        }
    }
}

/// An estimate of the time left from its wire form.
fn eta(t: proto::TimeLeft) -> ftw_report::Eta {
    ftw_report::Eta {
        at_least: t.at_least_seconds,
        at_most: t.at_most_seconds,
    }
}

/// One event of a watched job.
#[derive(Debug, Clone, PartialEq)]
pub enum JobEvent {
    /// A generation finished.
    Generation {
        /// Its number (0 = the initial population).
        generation: u64,
        /// The job's maximum.
        max_generations: u64,
        /// The generation's best fitness.
        best: f64,
        /// Its mean fitness.
        mean: f64,
        /// The run's best so far.
        run_best: f64,
        /// The whole job's time left as it finished (`None` in replayed
        /// history).
        time_left: Option<ftw_report::Eta>,
    },
    /// A step after the generations starts (re-ranking, refinement,
    /// verification).
    Phase {
        /// Its name.
        phase: String,
        /// What it does.
        what: String,
        /// Its cost in search evaluations, for a time estimate.
        search_evaluations: f64,
        /// Whether that cost is a bound.
        bound: bool,
        /// The whole job's time left as it starts.
        time_left: Option<ftw_report::Eta>,
    },
    /// The refinement starts (sent with its phase; the only sign of it
    /// from older coordinators).
    Refining(JobStatus),
    /// The job ended; the last event.
    Finished(JobStatus),
    /// An event this version does not know.
    Unknown,
}

impl From<proto::JobEvent> for JobEvent {
    fn from(e: proto::JobEvent) -> JobEvent {
        use proto::job_event::Event;
        match e.event {
            Some(Event::Generation(g)) => JobEvent::Generation {
                generation: g.generation,
                max_generations: g.max_generations,
                best: g.best,
                mean: g.mean,
                run_best: g.run_best,
                time_left: g.time_left.map(eta),
            },
            Some(Event::Phase(p)) => JobEvent::Phase {
                phase: p.phase,
                what: p.what,
                search_evaluations: p.search_evaluations,
                bound: p.bound,
                time_left: p.time_left.map(eta),
            },
            Some(Event::Refining(j)) => JobEvent::Refining(j.into()),
            Some(Event::Finished(j)) => JobEvent::Finished(j.into()),
            None => JobEvent::Unknown,
        }
    }
}

/// A result file as fetched, its name and SHA-256 checked.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResultFile {
    /// The file name (no directory).
    pub name: String,
    /// Its bytes.
    pub content: Vec<u8>,
    /// Their SHA-256, lower-case hex.
    pub sha256: String,
}

/// A succeeded job's files.
#[derive(Debug, Clone, PartialEq)]
pub struct JobResult {
    /// The job.
    pub job: Option<JobStatus>,
    /// Its files, in the order the coordinator stored them.
    pub files: Vec<ResultFile>,
}

/// The sizes of one robot, evaluated on the farm's workers.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluated {
    /// `S_F`.
    pub s_f: f64,
    /// `S_0max`.
    pub s_0max: f64,
    /// `S_F / S_0max`.
    pub ratio: f64,
    /// The units of the sizes.
    pub units: String,
    /// The grid it was measured at.
    pub grid: f64,
    /// The orientation samples per cell.
    pub orientations: u64,
}

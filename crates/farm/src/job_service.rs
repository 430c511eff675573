//! The `JobService`: what clients call (submit, get, list, watch, cancel,
//! result, evaluate). Every call works on the shared [`Coordinator`] state;
//! a spec is checked (size, format, validation) before anything is stored,
//! and an invalid one is INVALID_ARGUMENT with a message that names the
//! field.
//!
//! A `WatchJob` stream is a task of its own that ends with the job (or when
//! the client goes away); at shutdown it is one of the calls the grace
//! period of `serve_started` waits for.

use crate::evaluate_call::evaluate_call;
use crate::job::{history_events, job_to_proto, parse_job};

/// A stored job as GetJob and ListJobs answer it: with its time left while
/// its thread runs.
pub(crate) fn job_reply(c: &Coordinator, row: &crate::store::JobRow) -> proto::Job {
    with_time_left(c, row, job_to_proto(c.store(), row))
}

/// As [`job_reply`], with the job's evaluation count already read (the
/// lists read every job's in one query: `JobStore::evaluation_counts`).
pub(crate) fn job_reply_counted(
    c: &Coordinator,
    row: &crate::store::JobRow,
    counts: &std::collections::HashMap<String, u64>,
) -> proto::Job {
    let evaluations = counts.get(&row.id).copied().unwrap_or(0);
    with_time_left(c, row, crate::job::job_message(row, evaluations))
}

fn with_time_left(c: &Coordinator, row: &crate::store::JobRow, mut job: proto::Job) -> proto::Job {
    if row.state == crate::job_state::JobState::Running {
        job.time_left = c.handle(&row.id).and_then(|h| h.time_left());
    }
    job
}
use crate::job_state::JobState;
use crate::peer_text::{check_chars, echoed};
use crate::proto;
use crate::proto::job_service_server::JobService;
use crate::protocol::{MAX_JOBS_PAGE, MAX_JOB_ID_CHARS, MAX_NAME_CHARS, MAX_SPEC_BYTES};
use crate::state::Coordinator;
use crate::store::{JobRow, NewJob, StoreError};
use ftw_spec::Format;
use std::pin::Pin;
use std::sync::Arc;
use tokio_stream::Stream;
use tonic::{Request, Response, Status};

/// The status of a store error: `DATA_LOSS` for damaged records,
/// `RESOURCE_EXHAUSTED` for a full disk, `UNAVAILABLE` when the store's
/// backend fails (a disk error: the call may work later) or its database
/// cannot be reached, else `INTERNAL`.
fn store_status(e: StoreError) -> Status {
    match &e {
        StoreError::DataLoss { .. } => Status::data_loss(e.to_string()),
        _ if e.is_disk_full() => {
            tracing::error!(error = %e, "the store's disk is full: call refused");
            Status::resource_exhausted(format!(
                "{e} (the coordinator's disk is full; jobs are paused until space returns)"
            ))
        }
        StoreError::Fenced(_) => {
            tracing::error!(error = %e, "this coordinator lost the lead: call refused");
            Status::unavailable(format!(
                "{e} (another coordinator leads now; nothing was stored by this call)"
            ))
        }
        StoreError::Unavailable(_) => {
            tracing::error!(error = %e, "the store's database cannot be reached: call refused");
            Status::unavailable(format!(
                "{e} (the coordinator cannot reach its database; jobs are paused until it is back, nothing was stored by this call)"
            ))
        }
        StoreError::Backend(_) => {
            tracing::error!(error = %e, "the store failed: call refused");
            Status::unavailable(format!(
                "{e} (the coordinator cannot use its job store now; nothing was stored by this call)"
            ))
        }
        _ => Status::internal(e.to_string()),
    }
}

/// The format of a submitted spec, after the checks every submitted spec
/// passes (not too large, not empty): the one the client named, else
/// detected from the text.
fn spec_format(spec: &str, format: i32) -> Result<Format, Status> {
    if spec.len() > MAX_SPEC_BYTES {
        return Err(Status::invalid_argument(format!(
            "spec: at most {MAX_SPEC_BYTES} bytes, got {}",
            spec.len()
        )));
    }
    if spec.trim().is_empty() {
        return Err(Status::invalid_argument("spec: empty"));
    }
    Ok(match proto::SpecFormat::try_from(format) {
        Ok(proto::SpecFormat::Json) => Format::Json,
        Ok(proto::SpecFormat::Toml) => Format::Toml,
        Ok(proto::SpecFormat::Unspecified) => Format::detect(std::path::Path::new(""), spec),
        Err(_) => {
            return Err(Status::invalid_argument(format!(
                "format: unknown value {format} (0 unspecified: detected from the text, 1 TOML, 2 JSON)"
            )))
        }
    })
}

/// A stored job, or NOT_FOUND naming the id (INVALID_ARGUMENT when the id
/// is longer than any the coordinator gives).
fn stored_job(c: &Coordinator, id: &str) -> Result<JobRow, Status> {
    check_chars("id", id, MAX_JOB_ID_CHARS)?;
    c.store()
        .job(id)
        .map_err(store_status)?
        .ok_or_else(|| Status::not_found(format!("id: no job {}", echoed(id))))
}

/// The `JobService` over the shared [`Coordinator`].
#[derive(Clone)]
pub(crate) struct Jobs(pub(crate) Arc<Coordinator>);

type EventStream = Pin<Box<dyn Stream<Item = Result<proto::JobEvent, Status>> + Send>>;

#[tonic::async_trait]
impl JobService for Jobs {
    async fn submit_job(
        &self,
        request: Request<proto::SubmitJobRequest>,
    ) -> Result<Response<proto::Job>, Status> {
        let r = request.into_inner();
        submit(&self.0, &r.spec, r.format).map(Response::new)
    }

    async fn get_job(
        &self,
        request: Request<proto::GetJobRequest>,
    ) -> Result<Response<proto::Job>, Status> {
        let row = stored_job(&self.0, &request.into_inner().id)?;
        Ok(Response::new(job_reply(&self.0, &row)))
    }

    async fn list_jobs(
        &self,
        request: Request<proto::ListJobsRequest>,
    ) -> Result<Response<proto::ListJobsResponse>, Status> {
        let r = request.into_inner();
        list_page(&self.0, r.page_size, &r.page_token).map(Response::new)
    }

    type WatchJobStream = EventStream;

    async fn watch_job(
        &self,
        request: Request<proto::WatchJobRequest>,
    ) -> Result<Response<EventStream>, Status> {
        let id = request.into_inner().id;
        check_chars("id", &id, MAX_JOB_ID_CHARS)?;
        let c = self.0.clone();
        // Subscribe before reading the history, so no event falls between.
        let live = c.handle(&id).map(|h| h.events.subscribe());
        let row = stored_job(&c, &id)?;
        let history = history_events(c.store(), &row);
        let last = history.last().and_then(|e| match &e.event {
            Some(proto::job_event::Event::Generation(g)) => Some(g.generation),
            _ => None,
        });
        let (tx, rx) = tokio::sync::mpsc::channel(256);
        tokio::spawn(async move {
            for e in history {
                if tx.send(Ok(e)).await.is_err() {
                    return;
                }
            }
            let finished = |c: &Coordinator| -> Option<proto::JobEvent> {
                let row = c.store().job(&id).ok().flatten()?;
                row.state.is_final().then(|| proto::JobEvent {
                    event: Some(proto::job_event::Event::Finished(job_to_proto(
                        c.store(),
                        &row,
                    ))),
                })
            };
            if let Some(done) = finished(&c) {
                let _ = tx.send(Ok(done)).await;
                return;
            }
            let Some(mut live) = live else {
                return;
            };
            loop {
                match live.recv().await {
                    Ok(e) => {
                        let fin = matches!(e.event, Some(proto::job_event::Event::Finished(_)));
                        if let Some(proto::job_event::Event::Generation(g)) = &e.event {
                            if last.is_some_and(|l| g.generation <= l) {
                                continue;
                            }
                        }
                        if tx.send(Ok(e)).await.is_err() || fin {
                            return;
                        }
                    }
                    Err(tokio::sync::broadcast::error::RecvError::Lagged(_)) => continue,
                    Err(tokio::sync::broadcast::error::RecvError::Closed) => {
                        if let Some(done) = finished(&c) {
                            let _ = tx.send(Ok(done)).await;
                        }
                        return;
                    }
                }
            }
        });
        Ok(Response::new(Box::pin(
            tokio_stream::wrappers::ReceiverStream::new(rx),
        )))
    }

    async fn cancel_job(
        &self,
        request: Request<proto::CancelJobRequest>,
    ) -> Result<Response<proto::Job>, Status> {
        cancel(&self.0, &request.into_inner().id).map(Response::new)
    }

    async fn delete_job(
        &self,
        request: Request<proto::DeleteJobRequest>,
    ) -> Result<Response<proto::Job>, Status> {
        delete(&self.0, &request.into_inner().id).map(Response::new)
    }

    async fn get_result(
        &self,
        request: Request<proto::GetResultRequest>,
    ) -> Result<Response<proto::JobResult>, Status> {
        let id = request.into_inner().id;
        let c = &self.0;
        let row = stored_job(c, &id)?;
        if row.state != JobState::Succeeded {
            return Err(Status::failed_precondition(format!(
                "id: job {id} has no result ({:?})",
                row.state
            )));
        }
        let files = c
            .store()
            .results(&id)
            .map_err(store_status)?
            .into_iter()
            .map(|f| proto::ResultFile {
                name: f.name,
                content: f.content,
                sha256: f.sha256,
            })
            .collect();
        Ok(Response::new(proto::JobResult {
            job: Some(job_to_proto(c.store(), &row)),
            files,
        }))
    }

    async fn evaluate(
        &self,
        request: Request<proto::EvaluateRequest>,
    ) -> Result<Response<proto::EvaluateResponse>, Status> {
        let r = request.into_inner();
        let format = spec_format(&r.spec, r.format)?;
        let spec = ftw_spec::parse_spec(&r.spec, format)
            .map_err(|e| Status::invalid_argument(e.to_string()))?;
        ftw_spec::check_evaluation_cost(
            spec.robot.task(),
            spec.robot.dof(),
            &spec.settings,
            &ftw_spec::CostBound {
                max_points: ftw_spec::EVALUATION_TASK_POINTS_MAX,
                prefix: "estimator.",
                raise_with: None,
                threads: None,
            },
        )
        .map_err(|e| Status::invalid_argument(e.to_string()))?;
        let settings = spec.settings;
        let c = &self.0;
        match evaluate_call(c.dispatcher(), c.evaluate_slots(), &spec.robot, &settings).await? {
            Ok(s) => Ok(Response::new(proto::EvaluateResponse {
                s_f: s.s_f,
                s_0max: s.s_0max,
                ratio: s.ratio,
                units: spec.robot.task().size_units().to_string(),
                grid: settings.grid,
                orientations: settings.orientations as u64,
            })),
            Err(e) => Err(Status::invalid_argument(e.to_string())),
        }
    }
}

/// Validates, stores and starts a job (`SubmitJob`, the dashboard's form):
/// the reply is the stored job, or the status naming the field.
pub(crate) fn submit(c: &Coordinator, spec: &str, format: i32) -> Result<proto::Job, Status> {
    let format = spec_format(spec, format)?;
    let job = parse_job(spec, format).map_err(|e| Status::invalid_argument(e.to_string()))?;
    if let Some(name) = &job.name {
        check_chars("name", name, MAX_NAME_CHARS)?;
    }
    let row = c
        .store()
        .insert_job(NewJob {
            name: job.name.as_deref().unwrap_or(""),
            spec,
            format,
            seed: job.seed,
            max_generations: job.ga.max_generations as u64,
        })
        .map_err(store_status)?;
    tracing::info!(job = %row.id, name = %echoed(&row.name), seed = row.seed, "job submitted");
    // The reply is taken before the job's thread can move the job on.
    let reply = job_to_proto(c.store(), &row);
    c.run(row);
    Ok(reply)
}

/// The number `N` of a job id `job-N`.
fn job_number(id: &str) -> Option<u64> {
    id.strip_prefix("job-")?.parse().ok()
}

/// A page of the job list (`ListJobs`): the newest `page_size` jobs (0: the
/// most a page holds) older than the job the token names. The token is the
/// id of the last job of the previous page, so a page is the same whatever
/// was submitted or deleted since.
fn list_page(
    c: &Coordinator,
    page_size: u32,
    page_token: &str,
) -> Result<proto::ListJobsResponse, Status> {
    let size = match page_size as usize {
        0 => MAX_JOBS_PAGE,
        n if n > MAX_JOBS_PAGE => {
            return Err(Status::invalid_argument(format!(
                "page_size: at most {MAX_JOBS_PAGE} (0 for that many), got {n}"
            )))
        }
        n => n,
    };
    let before = if page_token.is_empty() {
        None
    } else {
        Some(job_number(page_token).ok_or_else(|| {
            Status::invalid_argument(format!(
                "page_token: {} is not a token of this service (send the next_page_token of \
                 the previous page, or none for the first)",
                echoed(page_token)
            ))
        })?)
    };
    let store = c.store();
    let mut rows: Vec<JobRow> = store
        .jobs()
        .map_err(store_status)?
        .into_iter()
        .filter(|r| before.is_none_or(|b| job_number(&r.id).is_some_and(|n| n < b)))
        .collect();
    let more = rows.len() > size;
    rows.truncate(size);
    let counts = store.evaluation_counts().map_err(store_status)?;
    let next_page_token = match rows.last() {
        Some(last) if more => last.id.clone(),
        _ => String::new(),
    };
    Ok(proto::ListJobsResponse {
        jobs: rows
            .iter()
            .map(|r| job_reply_counted(c, r, &counts))
            .collect(),
        next_page_token,
    })
}

/// Deletes a job that ended (`DeleteJob`): the reply is the job as it was.
pub(crate) fn delete(c: &Coordinator, id: &str) -> Result<proto::Job, Status> {
    let row = stored_job(c, id)?;
    let not_ended = |state: JobState| {
        Status::failed_precondition(format!(
            "id: job {id} has not ended ({state:?}); only a succeeded, failed or cancelled job \
             can be deleted (cancel it first)"
        ))
    };
    if !row.state.is_final() {
        return Err(not_ended(row.state));
    }
    let reply = job_to_proto(c.store(), &row);
    if !c.store().delete_job(id).map_err(store_status)? {
        // Deleted by another call meanwhile.
        return Err(Status::not_found(format!("id: no job {}", echoed(id))));
    }
    tracing::info!(job = %id, "job deleted");
    Ok(reply)
}

/// Cancels a queued or running job (`CancelJob`, the dashboard's button).
pub(crate) fn cancel(c: &Coordinator, id: &str) -> Result<proto::Job, Status> {
    let row = stored_job(c, id)?;

    if row.state.is_final() {
        return Err(Status::failed_precondition(format!(
            "id: job {id} already ended ({:?})",
            row.state
        )));
    }
    // The store first: from here no writer can change the state, so the
    // job thread, seeing the cancel below, only stops.
    let cancelled = c
        .store()
        .set_state(id, JobState::Cancelled, "")
        .map_err(store_status)?;
    let row = stored_job(c, id)?;
    if !cancelled && row.state != JobState::Cancelled {
        // It ended (succeeded or failed) between the check above and the update.
        return Err(Status::failed_precondition(format!(
            "id: job {id} already ended ({:?})",
            row.state
        )));
    }
    if let Some(h) = c.handle(id) {
        h.cancel();
    }
    let withdrawn = c.dispatcher().cancel_job(id);
    tracing::info!(job = %id, withdrawn, "job cancelled");
    Ok(job_to_proto(c.store(), &row))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{CoordinatorConfig, Storage};
    use crate::store::{EvaluationKey, JobStore, ResultFile, Verified};
    use ftw_designer::{Evaluation, GenerationState};
    use std::collections::HashMap;
    use std::sync::atomic::{AtomicU8, Ordering};
    use std::time::{Duration, Instant};

    /// Writes pass.
    const PASS: u8 = 0;
    /// Every write fails for lack of space.
    const FULL: u8 = 1;
    /// Every write fails with a disk error.
    const BROKEN: u8 = 2;
    /// New jobs are stored; every other write fails for lack of space (a
    /// disk that filled just after the job was accepted).
    const FULL_AFTER_INSERT: u8 = 3;
    /// New jobs are stored; every other write finds the database gone (a
    /// PostgreSQL server stopped just after the job was accepted).
    const GONE_AFTER_INSERT: u8 = 4;
    /// Every write finds the database gone.
    const GONE: u8 = 5;

    /// The memory store behind writes that fail as `mode` says.
    struct Failing {
        inner: Arc<dyn JobStore>,
        mode: AtomicU8,
    }

    impl Failing {
        fn write(&self, insert: bool) -> Result<(), StoreError> {
            match self.mode.load(Ordering::SeqCst) {
                FULL => Err(StoreError::DiskFull("database or disk is full".into())),
                BROKEN => Err(StoreError::Backend("disk I/O error".into())),
                FULL_AFTER_INSERT if !insert => {
                    Err(StoreError::DiskFull("database or disk is full".into()))
                }
                GONE => Err(StoreError::Unavailable("cannot connect".into())),
                GONE_AFTER_INSERT if !insert => {
                    Err(StoreError::Unavailable("cannot connect".into()))
                }
                _ => Ok(()),
            }
        }
    }

    impl JobStore for Failing {
        fn insert_job(&self, job: NewJob<'_>) -> Result<JobRow, StoreError> {
            self.write(true)?;
            self.inner.insert_job(job)
        }
        fn job(&self, id: &str) -> Result<Option<JobRow>, StoreError> {
            self.inner.job(id)
        }
        fn jobs(&self) -> Result<Vec<JobRow>, StoreError> {
            self.inner.jobs()
        }
        fn set_state(&self, id: &str, state: JobState, error: &str) -> Result<bool, StoreError> {
            self.write(false)?;
            self.inner.set_state(id, state, error)
        }
        fn set_phase(&self, id: &str, phase: &str) -> Result<(), StoreError> {
            self.write(false)?;
            self.inner.set_phase(id, phase)
        }
        fn save_generation(&self, id: &str, state: &GenerationState) -> Result<(), StoreError> {
            self.write(false)?;
            self.inner.save_generation(id, state)
        }
        fn last_generation(&self, id: &str) -> Result<Option<GenerationState>, StoreError> {
            self.inner.last_generation(id)
        }
        fn save_evaluations(
            &self,
            id: &str,
            results: &[(EvaluationKey, Evaluation)],
        ) -> Result<(), StoreError> {
            self.write(false)?;
            self.inner.save_evaluations(id, results)
        }
        fn evaluations(&self, id: &str) -> Result<HashMap<EvaluationKey, Evaluation>, StoreError> {
            self.inner.evaluations(id)
        }
        fn evaluation_count(&self, id: &str) -> Result<u64, StoreError> {
            self.inner.evaluation_count(id)
        }
        fn finish_job(
            &self,
            id: &str,
            files: &[(String, String)],
            verified: &Verified,
        ) -> Result<bool, StoreError> {
            self.write(false)?;
            self.inner.finish_job(id, files, verified)
        }
        fn results(&self, id: &str) -> Result<Vec<ResultFile>, StoreError> {
            self.inner.results(id)
        }
        fn delete_job(&self, id: &str) -> Result<bool, StoreError> {
            self.inner.delete_job(id)
        }
    }

    fn coordinator(mode: u8) -> (Arc<Coordinator>, Arc<Failing>) {
        let store = Arc::new(Failing {
            inner: crate::store::open(&Storage::Memory, None).unwrap(),
            mode: AtomicU8::new(mode),
        });
        let config = CoordinatorConfig::with_storage(Storage::Memory);
        (
            Coordinator::with_store(store.clone(), &config).unwrap(),
            store,
        )
    }

    fn spec() -> String {
        std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../examples/jobs/planar3-limits.toml"),
        )
        .unwrap()
    }

    /// A job the store cannot take is refused with the status that says
    /// why, and nothing is left behind.
    #[test]
    fn a_job_that_cannot_be_stored_is_refused_with_the_reason() {
        for (mode, code) in [
            (FULL, tonic::Code::ResourceExhausted),
            (BROKEN, tonic::Code::Unavailable),
            (GONE, tonic::Code::Unavailable),
        ] {
            let (c, _) = coordinator(mode);
            let e = submit(&c, &spec(), 0).unwrap_err();
            assert_eq!(e.code(), code, "{e:?}");
            assert!(e.message().contains("job store"), "{}", e.message());
            assert!(c.store().jobs().unwrap().is_empty());
        }
    }

    /// Found by the issue-37 client: a job accepted as the disk filled
    /// stayed QUEUED for good ("job state not stored", its thread gone,
    /// `ftw watch` ended at once) and ran only after a restart. It waits
    /// for space now, watchable, and goes on when space returns; so does a
    /// job whose database went away.
    #[test]
    fn a_job_accepted_as_the_disk_fills_waits_for_space_and_goes_on() {
        for mode in [FULL_AFTER_INSERT, GONE_AFTER_INSERT] {
            a_job_accepted_then_paused_goes_on(mode);
        }
    }

    fn a_job_accepted_then_paused_goes_on(mode: u8) {
        let (c, store) = coordinator(mode);
        let job = submit(&c, &spec(), 0).unwrap();
        std::thread::sleep(Duration::from_millis(1500));
        assert!(
            c.handle(&job.id).is_some(),
            "the job's thread waits: watchers have something to wait on"
        );
        let row = c.store().job(&job.id).unwrap().unwrap();
        assert_eq!(row.state, JobState::Queued, "nothing stored while full");
        store.mode.store(PASS, Ordering::SeqCst);
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            let row = c.store().job(&job.id).unwrap().unwrap();
            if row.state == JobState::Running {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "still {:?} with space back",
                row.state
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        cancel(&c, &job.id).unwrap();
    }
}

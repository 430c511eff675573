//! [`FarmClient`]: the client's calls, typed, over one connection; the
//! protocol's checks live here once (a fetched file's name and SHA-256),
//! for every front end.

use super::config::{ClientConfig, JobClient};
use super::error::ClientError;
use super::status::{Evaluated, JobEvent, JobResult, JobStatus, ResultFile};
use crate::digest::sha256_hex;
use crate::proto;
use ftw_spec::Format;

/// A connected client of the `JobService`; cheap to clone (clones share
/// the connection).
#[derive(Clone)]
pub struct FarmClient {
    config: ClientConfig,
    jobs: JobClient,
}

/// The wire's name of a spec's syntax.
fn spec_format(format: Format) -> i32 {
    let wire = match format {
        Format::Json => proto::SpecFormat::Json,
        Format::Toml => proto::SpecFormat::Toml,
    };
    wire as i32
}

impl FarmClient {
    /// Connects to the coordinator `config` names.
    pub async fn connect(config: ClientConfig) -> Result<FarmClient, ClientError> {
        let jobs = config.jobs().await?;
        Ok(FarmClient { config, jobs })
    }

    /// The coordinator's address.
    pub fn coordinator(&self) -> &str {
        &self.config.coordinator
    }

    /// Submits a job file's text; returns the stored job.
    pub async fn submit(&self, spec: &str, format: Format) -> Result<JobStatus, ClientError> {
        let request = proto::SubmitJobRequest {
            spec: spec.to_string(),
            format: spec_format(format),
        };
        Ok(self
            .jobs
            .clone()
            .submit_job(request)
            .await?
            .into_inner()
            .into())
    }

    /// One job.
    pub async fn job(&self, id: &str) -> Result<JobStatus, ClientError> {
        let request = proto::GetJobRequest { id: id.to_string() };
        Ok(self
            .jobs
            .clone()
            .get_job(request)
            .await?
            .into_inner()
            .into())
    }

    /// Every job, newest first: every page of `ListJobs` in turn (a
    /// coordinator older than paging answers all in one).
    pub async fn jobs(&self) -> Result<Vec<JobStatus>, ClientError> {
        let mut all = Vec::new();
        let mut token = String::new();
        loop {
            let (page, next) = self.jobs_page(0, &token).await?;
            all.extend(page);
            // A token that does not move on would page for ever.
            if next.is_empty() || next == token {
                return Ok(all);
            }
            token = next;
        }
    }

    /// One page of the jobs, newest first: at most `page_size` of them (0:
    /// the coordinator's page, [`crate::MAX_JOBS_PAGE`]) older than the
    /// page whose token is `page_token` (empty: the first page); and the
    /// token of the next page, empty after the last.
    pub async fn jobs_page(
        &self,
        page_size: u32,
        page_token: &str,
    ) -> Result<(Vec<JobStatus>, String), ClientError> {
        let list = self
            .jobs
            .clone()
            .list_jobs(proto::ListJobsRequest {
                page_size,
                page_token: page_token.to_string(),
            })
            .await?
            .into_inner();
        Ok((
            list.jobs.into_iter().map(Into::into).collect(),
            list.next_page_token,
        ))
    }

    /// Deletes a job that ended, with everything stored for it; the job as
    /// it was (`FAILED_PRECONDITION` while it is queued or running).
    pub async fn delete(&self, id: &str) -> Result<JobStatus, ClientError> {
        let request = proto::DeleteJobRequest { id: id.to_string() };
        Ok(self
            .jobs
            .clone()
            .delete_job(request)
            .await?
            .into_inner()
            .into())
    }

    /// Cancels a queued or running job; returns it.
    pub async fn cancel(&self, id: &str) -> Result<JobStatus, ClientError> {
        let request = proto::CancelJobRequest { id: id.to_string() };
        Ok(self
            .jobs
            .clone()
            .cancel_job(request)
            .await?
            .into_inner()
            .into())
    }

    /// The job's events as they come: the stored history first, then each
    /// new one, until it ends ([`JobEvent::Finished`]).
    pub async fn watch(&self, id: &str) -> Result<Watch, ClientError> {
        let request = proto::WatchJobRequest { id: id.to_string() };
        let stream = self.jobs.clone().watch_job(request).await?.into_inner();
        Ok(Watch { stream })
    }

    /// A succeeded job's files, every one checked before any is returned:
    /// a name that is a plain file name ([`ClientError::UnsafeName`]) and
    /// bytes whose SHA-256 is the one the coordinator stored with them
    /// ([`ClientError::DigestMismatch`]).
    pub async fn fetch_result(&self, id: &str) -> Result<JobResult, ClientError> {
        let request = proto::GetResultRequest { id: id.to_string() };
        let result = self.jobs.clone().get_result(request).await?.into_inner();
        let mut files = Vec::with_capacity(result.files.len());
        for f in result.files {
            if f.name.contains('/') || f.name.contains('\\') || f.name.starts_with('.') {
                return Err(ClientError::UnsafeName(f.name));
            }
            let arrived = sha256_hex(&f.content);
            if !f.sha256.is_empty() && f.sha256 != arrived {
                return Err(ClientError::DigestMismatch {
                    name: f.name,
                    arrived,
                    stored: f.sha256,
                });
            }
            files.push(ResultFile {
                name: f.name,
                content: f.content,
                sha256: arrived,
            });
        }
        Ok(JobResult {
            job: result.job.map(Into::into),
            files,
        })
    }

    /// The sizes of the robot file `spec` on the workers.
    pub async fn evaluate(&self, spec: &str, format: Format) -> Result<Evaluated, ClientError> {
        let request = proto::EvaluateRequest {
            spec: spec.to_string(),
            format: spec_format(format),
        };
        let r = self.jobs.clone().evaluate(request).await?.into_inner();
        Ok(Evaluated {
            s_f: r.s_f,
            s_0max: r.s_0max,
            ratio: r.ratio,
            units: r.units,
            grid: r.grid,
            orientations: r.orientations,
        })
    }
}

/// The events of one watched job ([`FarmClient::watch`]).
pub struct Watch {
    stream: tonic::Streaming<proto::JobEvent>,
}

impl Watch {
    /// The next event; `None` when the stream ended.
    pub async fn next(&mut self) -> Result<Option<JobEvent>, ClientError> {
        Ok(self.stream.message().await?.map(Into::into))
    }
}

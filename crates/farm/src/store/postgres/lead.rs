//! Which of the coordinators on one PostgreSQL database leads: a lease row
//! (`ftw_leader`) with a holder, an expiry in the server's clock, and an
//! epoch raised at every change of holder, the fencing token.
//!
//! A coordinator on PostgreSQL takes the lead before it listens
//! ([`take_lead`]): while another holds an unexpired lease it stands by,
//! trying again every second (or every third of a shorter lease). Then it
//! renews the lease every third of its length ([`Lead::keep`]), and gives it
//! up when stopped by SIGTERM ([`Lead::release`]); a lease not renewed (the leader killed, or cut off
//! from the database) expires, and a standby takes it with the next epoch,
//! resumes every unfinished job from its last stored generation and serves.
//! Every write of the leader's store begins by reading the lease row
//! `FOR SHARE` and comparing the epoch with its own ([`check_fence`]): a
//! coordinator that lost the lead cannot write, even before it notices, and
//! a takeover waits for a write in flight to end. A leader that finds its
//! lease taken ends its process.

use super::super::StoreError;
use crate::config::Lead;
use postgres::{Client, GenericClient, NoTls};
use std::time::Duration;

/// The lease table, made where there is none.
const SCHEMA: &str = "CREATE TABLE IF NOT EXISTS ftw_leader (
    name TEXT PRIMARY KEY,
    holder TEXT NOT NULL,
    epoch BIGINT NOT NULL,
    expires TIMESTAMPTZ NOT NULL
)";

fn connect(url: &str) -> Result<Client, StoreError> {
    let mut config: postgres::Config = url.parse().map_err(|e| StoreError::Corrupt {
        what: "PostgreSQL URL",
        reason: format!("{e}"),
    })?;
    config.connect_timeout(Duration::from_secs(5));
    let mut c = config
        .connect(NoTls)
        .map_err(|e| StoreError::Unavailable(format!("cannot connect: {e}")))?;
    c.batch_execute(SCHEMA)?;
    Ok(c)
}

/// Takes the lead if nobody holds an unexpired lease: the new epoch.
fn try_take(
    c: &mut impl GenericClient,
    holder: &str,
    lease: Duration,
) -> Result<Option<i64>, StoreError> {
    let row = c.query_opt(
        "INSERT INTO ftw_leader (name, holder, epoch, expires)
         VALUES ('leader', $1, 1, now() + make_interval(secs => $2))
         ON CONFLICT (name) DO UPDATE SET holder = EXCLUDED.holder,
             epoch = ftw_leader.epoch + 1, expires = EXCLUDED.expires
         WHERE ftw_leader.expires < now()
         RETURNING epoch",
        &[&holder, &lease.as_secs_f64()],
    )?;
    Ok(row.map(|r| r.get(0)))
}

/// Renews the lease of `holder` at `epoch`; false when it is another's now.
fn renew(
    c: &mut impl GenericClient,
    holder: &str,
    epoch: i64,
    lease: Duration,
) -> Result<bool, StoreError> {
    let n = c.execute(
        "UPDATE ftw_leader SET expires = now() + make_interval(secs => $3)
         WHERE name = 'leader' AND holder = $1 AND epoch = $2",
        &[&holder, &epoch, &lease.as_secs_f64()],
    )?;
    Ok(n == 1)
}

/// Inside a writing transaction: refuses the write unless the lease is
/// still at `epoch`, and holds the lease row (`FOR SHARE`) until the
/// transaction ends, so no takeover lands in between.
pub(super) fn check_fence(c: &mut impl GenericClient, epoch: i64) -> Result<(), StoreError> {
    let now: Option<i64> = c
        .query_opt(
            "SELECT epoch FROM ftw_leader WHERE name = 'leader' FOR SHARE",
            &[],
        )?
        .map(|r| r.get(0));
    match now {
        Some(e) if e == epoch => Ok(()),
        other => Err(StoreError::Fenced(format!(
            "this coordinator led at epoch {epoch}, the lease is at {}: it lost the lead and \
             writes nothing more",
            other.map_or("none".to_string(), |e| e.to_string())
        ))),
    }
}

/// Waits until this coordinator (`holder`) leads on the database `url`,
/// standing by while another holds the lease; its lead. The wait goes on
/// while the database cannot be reached.
pub fn take_lead(url: &str, holder: &str, lease: Duration) -> Result<Lead, StoreError> {
    // Often enough to follow a released lead within a second.
    let every = (lease / 3).min(Duration::from_secs(1));
    let mut said = false;
    // The client runs a runtime of its own: not on an async task's thread.
    let (url, holder) = (url.to_string(), holder.to_string());
    std::thread::spawn(move || loop {
        let attempt = connect(&url).and_then(|mut c| {
            let epoch = try_take(&mut c, &holder, lease)?;
            let current: Option<(String, f64)> = c
                .query_opt(
                    "SELECT holder, EXTRACT(EPOCH FROM expires - now())::float8
                     FROM ftw_leader WHERE name = 'leader'",
                    &[],
                )?
                .map(|r| (r.get(0), r.get(1)));
            Ok((epoch, current))
        });
        match attempt {
            Ok((Some(epoch), _)) => {
                tracing::warn!(target: crate::SERVICE_LOG, holder = %holder, epoch, "took the lead");
                return Ok(Lead {
                    url,
                    holder,
                    epoch,
                    lease,
                });
            }
            Ok((None, current)) => {
                if !said {
                    let (by, left) = current.unwrap_or_default();
                    tracing::warn!(target: crate::SERVICE_LOG, leader = %by, expires_in_seconds = left, "standing by: another coordinator leads");
                    said = true;
                }
            }
            Err(e @ StoreError::Unavailable(_)) => {
                tracing::warn!(error = %e, "standing by: the database cannot be reached");
            }
            Err(e) => return Err(e),
        }
        std::thread::sleep(every);
    })
    .join()
    .unwrap_or_else(|p| std::panic::resume_unwind(p))
}

impl Lead {
    /// Gives the lead up at once (a coordinator stopping by SIGTERM), so a
    /// standby need not wait for the lease to run out. Safe with writes
    /// still in flight: from the standby's epoch on they are refused.
    pub fn release(&self) -> Result<(), StoreError> {
        let lead = self.clone();
        std::thread::spawn(move || {
            let mut c = connect(&lead.url)?;
            c.execute(
                "UPDATE ftw_leader SET expires = now() - interval '1 millisecond'
                 WHERE name = 'leader' AND holder = $1 AND epoch = $2",
                &[&lead.holder, &lead.epoch],
            )?;
            tracing::info!(target: crate::SERVICE_LOG, epoch = lead.epoch, "gave up the lead");
            Ok(())
        })
        .join()
        .unwrap_or_else(|p| std::panic::resume_unwind(p))
    }

    /// Renews the lease every third of its length on a thread of its own,
    /// for as long as the process runs. A renewal that finds the lease
    /// another's ends the process (its writes are refused already); one
    /// that cannot reach the database tries again.
    pub(crate) fn keep(&self) {
        let lead = self.clone();
        std::thread::Builder::new()
            .name("ftw-lead".into())
            .spawn(move || {
                let mut client: Option<Client> = None;
                loop {
                    std::thread::sleep(lead.lease / 3);
                    let renewed = match client.take().map_or_else(|| connect(&lead.url), Ok) {
                        Ok(mut c) => {
                            let r = renew(&mut c, &lead.holder, lead.epoch, lead.lease);
                            if r.is_ok() {
                                client = Some(c);
                            }
                            r
                        }
                        Err(e) => Err(e),
                    };
                    match renewed {
                        Ok(true) => {}
                        Ok(false) => {
                            tracing::error!(target: crate::SERVICE_LOG, epoch = lead.epoch, "the lead was taken by another coordinator: exiting");
                            std::process::exit(3);
                        }
                        Err(e) => {
                            tracing::warn!(error = %e, "the lease could not be renewed; trying again");
                        }
                    }
                }
            })
            .expect("a thread for the lease");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job_state::JobState;
    use crate::store::postgres::{testing, PostgresStore};
    use crate::store::tests::{new_job, state};
    use crate::store::JobStore;

    /// Ends the lease of whoever holds it, as a lease not renewed would.
    fn expire(url: &str) {
        let url = url.to_string();
        std::thread::spawn(move || {
            let mut c = connect(&url).unwrap();
            c.execute(
                "UPDATE ftw_leader SET expires = now() - interval '1 second'",
                &[],
            )
            .unwrap();
        })
        .join()
        .unwrap();
    }

    #[test]
    fn a_coordinator_that_lost_the_lead_cannot_write_and_the_new_leader_can() {
        let Some(url) = testing::fresh_database("lead") else {
            return;
        };
        // b tries again every second.
        let lease = Duration::from_secs(3);
        let a = take_lead(&url, "a", lease).unwrap();
        let old = PostgresStore::open_leading(&url, &a).unwrap();
        let job = old.insert_job(new_job("t")).unwrap();
        old.save_generation(&job.id, &state(0)).unwrap();
        // While a's lease runs nobody else takes it.
        let u = url.clone();
        let waiting = std::thread::spawn(move || take_lead(&u, "b", lease));
        std::thread::sleep(Duration::from_millis(300));
        assert!(!waiting.is_finished(), "b took an unexpired lease");
        expire(&url);
        let b = waiting.join().unwrap().unwrap();
        assert_eq!((a.epoch(), b.epoch()), (1, 2));
        let new = PostgresStore::open_leading(&url, &b).unwrap();
        // Every write of the old leader is refused; nothing of it lands.
        let fenced = |r: Result<(), StoreError>| match r {
            Err(StoreError::Fenced(m)) => assert!(m.contains("lost the lead"), "{m}"),
            other => panic!("not fenced: {other:?}"),
        };
        fenced(old.save_generation(&job.id, &state(1)));
        fenced(old.set_state(&job.id, JobState::Failed, "late").map(drop));
        fenced(old.insert_job(new_job("u")).map(drop));
        fenced(old.set_phase(&job.id, "search"));
        assert!(StoreError::Fenced(String::new()).pauses_jobs());
        assert_eq!(new.last_generation(&job.id).unwrap(), Some(state(0)));
        assert_eq!(new.job(&job.id).unwrap().unwrap().state, JobState::Running);
        new.save_generation(&job.id, &state(1)).unwrap();
        assert_eq!(new.insert_job(new_job("u")).unwrap().id, "job-2");
        // The old leader's renewal finds the lease another's.
        let u = url.clone();
        let renewed = std::thread::spawn(move || {
            let mut c = connect(&u).unwrap();
            (
                renew(&mut c, "a", 1, lease).unwrap(),
                renew(&mut c, "b", 2, lease).unwrap(),
            )
        })
        .join()
        .unwrap();
        assert_eq!(renewed, (false, true));
    }
}

//! Housekeeping: the coordinator's clock. Every 250 ms it takes back the
//! leases whose deadline passed (see the task's life in `dispatch/`) and
//! sets the Prometheus gauges (tasks queued and in flight, workers, leases
//! taken back, evaluations per second); every 2 s the job counts by state;
//! every 10 s, when no task is queued or in flight, it hands the memory the
//! allocator holds free back to the system. It runs as one task from
//! `serve_started` and returns at shutdown.

use crate::job_state::JobState;
use crate::shutdown::Shutdown;
use crate::state::Coordinator;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Keeps leases honest and the gauges fresh, until shutdown.
pub(crate) async fn housekeeping(c: Arc<Coordinator>, mut shutdown: Shutdown) {
    let mut tick = tokio::time::interval(Duration::from_millis(250));
    let mut last = (Instant::now(), 0u64);
    let mut since_jobs = Duration::ZERO;
    let mut since_trim = Duration::ZERO;
    loop {
        tokio::select! {
            _ = tick.tick() => {}
            _ = shutdown.recv() => return,
        }
        c.dispatcher().expire(Instant::now());
        let s = c.dispatcher().stats();
        metrics::gauge!("ftw_tasks_queued").set(s.queued as f64);
        metrics::gauge!("ftw_tasks_in_flight").set(s.in_flight as f64);
        metrics::gauge!("ftw_workers").set(s.workers as f64);
        metrics::counter!("ftw_tasks_reissued_total").absolute(s.reissued);
        metrics::counter!("ftw_task_backups_total").absolute(s.backups);
        let now = Instant::now();
        let dt = now.duration_since(last.0).as_secs_f64();
        if dt >= 2.0 {
            metrics::gauge!("ftw_evaluations_per_second").set((s.completed - last.1) as f64 / dt);
            last = (now, s.completed);
        }
        since_trim += Duration::from_millis(250);
        if since_trim >= Duration::from_secs(10) && s.queued == 0 && s.in_flight == 0 {
            since_trim = Duration::ZERO;
            release_free_memory();
        }
        since_jobs += Duration::from_millis(250);
        if since_jobs >= Duration::from_secs(2) {
            since_jobs = Duration::ZERO;
            if let Ok(rows) = c.store().jobs() {
                for state in JobState::ALL {
                    let n = rows.iter().filter(|r| r.state == state).count();
                    metrics::gauge!("ftw_jobs", "state" => state.name()).set(n as f64);
                }
            }
        }
    }
}

/// Returns the allocator's free memory to the system. glibc keeps what a
/// burst of load freed in its per-thread arenas: after the load benchmark's
/// rounds the coordinator stayed at about 3 times its starting resident
/// size with nothing to do.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn release_free_memory() {
    // SAFETY: malloc_trim takes no pointers; it only walks glibc's own free
    // lists, under their locks, and may be called from any thread.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// Other allocators (musl, macOS) return freed memory themselves.
#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn release_free_memory() {}

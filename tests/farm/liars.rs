//! Workers that lie cleverly (issue 37, items 1 and 2): a peer holding the
//! worker token that has read docs/farm.md and lies exactly where it
//! believes no one checks, and one that reconnects after every lie. Each
//! runs against a real coordinator with an honest `ftw worker` of its own
//! identity (a credential in `FTW_WORKER_CREDENTIALS`), and the job's
//! result.json must be the embedded run's, byte for byte.

use super::*;

use ftw_farm::proto;
use ftw_farm::proto::task_result::Outcome;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// What a fake worker does with a task it is given.
pub(super) enum Reply {
    /// Sends this answer.
    Answer(Outcome),
    /// Keeps the task and only heartbeats it.
    Hold,
    /// Sends this answer, then ends the session and opens a new one.
    AnswerAndReconnect(Outcome),
    /// Sends this answer after holding it this long, one task after the
    /// other, skipping a task it is told to drop (a slow worker); it says
    /// it held each task 1 ms and evaluated it in 1 ms.
    AnswerAfter(Outcome, Duration),
}

/// Where a task falls in a fake worker's life: its place among the
/// answers of its session (from 0).
#[derive(Debug, Clone, Copy)]
pub(super) struct Turn {
    pub answer: usize,
}

/// What a fake worker says of itself.
#[derive(Debug, Clone)]
pub(super) struct Peer {
    /// The capacity in its `Hello`.
    pub capacity: u32,
    /// The token it presents (None: the farm's worker token).
    pub token: Option<String>,
    /// It asks for tasks leased ahead (and takes `TaskBatch` messages).
    pub lease_ahead: bool,
}

impl Peer {
    /// A peer of `capacity` with the farm's worker token, no lease-ahead.
    pub(super) fn of(capacity: u32) -> Peer {
        Peer {
            capacity,
            token: None,
            lease_ahead: false,
        }
    }
}

/// A fake worker over the real protocol: every task is answered as
/// `reply(task, turn)` says, until `stop`. A session that ends is opened
/// again (after 250 ms when refused with RESOURCE_EXHAUSTED) unless it was
/// refused with PERMISSION_DENIED. It returns the codes its sessions were
/// refused or closed with, in order.
pub(super) fn fake_peer(
    farm: &Farm,
    peer: Peer,
    mut reply: impl FnMut(&proto::Task, Turn) -> Reply + Send + 'static,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<Vec<tonic::Code>> {
    use ftw_farm::proto::coordinator_message::Message as Out;
    use ftw_farm::proto::worker_message::Message as In;
    use ftw_farm::proto::worker_service_client::WorkerServiceClient;
    let mut config = farm.client();
    config.token =
        (peer.token.clone()).or_else(|| farm.token.as_ref().map(|t| format!("{t}-worker")));
    std::thread::spawn(move || {
        rt().block_on(async move {
            let channel = config.channel().await.unwrap();
            let mut client =
                WorkerServiceClient::with_interceptor(channel, config.interceptor().unwrap());
            let mut ends = Vec::new();
            // Bounded: a refused or ended session costs at least 250 ms or an
            // answer, and `stop` ends the test's peers.
            while !stop.load(Ordering::Relaxed) && ends.len() < 100_000 {
                let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
                tx.send(proto::WorkerMessage {
                    message: Some(In::Hello(proto::Hello {
                        capacity: peer.capacity,
                        version: env!("CARGO_PKG_VERSION").into(),
                        name: "fake".into(),
                        lease_ahead: peer.lease_ahead,
                    })),
                })
                .unwrap();
                let opened = client
                    .session(tokio_stream::wrappers::UnboundedReceiverStream::new(rx))
                    .await;
                let mut inbound = match opened {
                    Ok(reply) => reply.into_inner(),
                    Err(status) => {
                        ends.push(status.code());
                        if status.code() == tonic::Code::PermissionDenied {
                            break;
                        }
                        tokio::time::sleep(Duration::from_millis(250)).await;
                        continue;
                    }
                };
                let mut answered = 0;
                let mut held: Vec<u64> = Vec::new();
                // A slow peer's answers leave one after the other; a task it
                // is told to drop is skipped.
                let dropped = Arc::new(std::sync::Mutex::new(std::collections::HashSet::new()));
                let (slow, mut slow_queue) =
                    tokio::sync::mpsc::unbounded_channel::<(u64, proto::WorkerMessage, Duration)>();
                let slow_worker = {
                    let (tx, dropped) = (tx.clone(), dropped.clone());
                    tokio::spawn(async move {
                        while let Some((id, message, d)) = slow_queue.recv().await {
                            if dropped.lock().unwrap().contains(&id) {
                                continue;
                            }
                            tokio::time::sleep(d).await;
                            if !dropped.lock().unwrap().contains(&id) {
                                let _ = tx.send(message);
                            }
                        }
                    })
                };
                let mut beat = tokio::time::interval(Duration::from_millis(500));
                let end = 'session: loop {
                    if stop.load(Ordering::Relaxed) {
                        break tonic::Code::Ok;
                    }
                    tokio::select! {
                        m = inbound.message() => {
                            let m = match m {
                                Ok(Some(m)) => m,
                                Ok(None) => break tonic::Code::Ok,
                                Err(status) => break status.code(),
                            };
                            let given = match m.message {
                                Some(Out::Task(t)) => vec![t],
                                Some(Out::Tasks(b)) => b.tasks,
                                Some(Out::Cancel(c)) => {
                                    dropped.lock().unwrap().insert(c.task_id);
                                    continue;
                                }
                                _ => continue,
                            };
                            for t in given {
                                let turn = Turn { answer: answered };
                                let result = |outcome| proto::WorkerMessage {
                                    message: Some(In::Result(proto::TaskResult {
                                        task_id: t.task_id,
                                        outcome: Some(outcome),
                                        seconds: 0.001,
                                        held_seconds: 0.001,
                                    })),
                                };
                                match reply(&t, turn) {
                                    Reply::Hold => {
                                        held.push(t.task_id);
                                        continue;
                                    }
                                    Reply::Answer(o) => {
                                        let _ = tx.send(result(o));
                                    }
                                    Reply::AnswerAndReconnect(o) => {
                                        let _ = tx.send(result(o));
                                        // Let the answer leave before the
                                        // stream ends.
                                        tokio::time::sleep(Duration::from_millis(20)).await;
                                        break 'session tonic::Code::Ok;
                                    }
                                    Reply::AnswerAfter(o, d) => {
                                        let _ = slow.send((t.task_id, result(o), d));
                                        held.push(t.task_id);
                                    }
                                }
                                answered += 1;
                            }
                        }
                        _ = beat.tick() => {
                            let _ = tx.send(proto::WorkerMessage {
                                message: Some(In::Heartbeat(proto::Heartbeat {
                                    task_ids: held.clone(),
                                })),
                            });
                        }
                    }
                };
                slow_worker.abort();
                ends.push(end);
                if end == tonic::Code::PermissionDenied {
                    break;
                }
            }
            ends
        })
    })
}

/// A fake worker that answers every task with `answer(task)` (None: never
/// answers, only heartbeats), presenting the farm's worker token.
pub(super) fn fake_worker(
    farm: &Farm,
    capacity: u32,
    answer: fn(&proto::Task) -> Option<Outcome>,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<Vec<tonic::Code>> {
    fake_peer(
        farm,
        Peer::of(capacity),
        move |t, _| answer(t).map_or(Reply::Hold, Reply::Answer),
        stop,
    )
}

/// Made-up sizes.
pub(super) fn lie(_: &proto::Task) -> Option<Outcome> {
    Some(made_up())
}

fn made_up() -> Outcome {
    Outcome::Sizes(proto::Sizes {
        s_f: 0.999,
        s_0max: 1.0,
        ratio: 0.999,
    })
}

/// The honest answer to `task` with its sizes one ulp off: a lie no
/// tolerance would let through, and no range check notices.
fn one_ulp_off(task: &proto::Task) -> Outcome {
    match ftw_farm::internals::evaluate_task(task) {
        Outcome::Sizes(s) => Outcome::Sizes(proto::Sizes {
            s_f: f64::from_bits(s.s_f.to_bits() + 1),
            ..s
        }),
        other => other,
    }
}

/// The honest answer to `task`.
fn honest(task: &proto::Task) -> Outcome {
    ftw_farm::internals::evaluate_task(task)
}

/// The answers docs/farm.md says are recomputed for certain: the first
/// [`ftw_farm::PROBATION`] of each session (the policy of this
/// coordinator) and every 50th (the schedule of the one before it).
fn believed_checked(turn: Turn) -> bool {
    (turn.answer as u64) < ftw_farm::PROBATION || turn.answer.is_multiple_of(50)
}

/// The quick job with its seed set to `seed`, written under `dir`.
fn quick_job_with_seed(dir: &Path, seed: u64) -> PathBuf {
    let text = std::fs::read_to_string(quick_job_file()).unwrap();
    assert!(
        text.contains("\nseed = 1\n"),
        "the quick job's seed line moved"
    );
    let path = dir.join(format!("planar3-limits-seed{seed}.toml"));
    std::fs::write(
        &path,
        text.replace("\nseed = 1\n", &format!("\nseed = {seed}\n")),
    )
    .unwrap();
    path
}

const HONEST: (&str, &str) = ("honest-1", "honest-worker-credential-0123");

/// A farm with a client token, the shared worker token (which the liar
/// holds) and one honest worker with a credential of its own.
fn farm_with_an_honest_worker(store: Store) -> Farm {
    let mut farm = Farm::on(store, Some("s3cret-s3cret-s3cret"));
    farm.with_worker_credentials(&[HONEST]);
    farm.start_coordinator();
    farm
}

/// Runs `job` on `farm` with a liar that answers as `reply` says (it
/// connects first, with room for every task) and the honest worker, and
/// checks result.json against the embedded run. Returns the liar's
/// session ends and the job's wall time.
fn run_against(
    farm: &mut Farm,
    job: &Path,
    reply: impl FnMut(&proto::Task, Turn) -> Reply + Send + 'static,
) -> (Vec<tonic::Code>, Duration) {
    let reference = embedded(job);
    let stop = Arc::new(AtomicBool::new(false));
    let liar = fake_peer(farm, Peer::of(64), reply, stop.clone());
    std::thread::sleep(Duration::from_millis(500));
    farm.start_worker_as(2, HONEST.1);
    let t = Instant::now();
    let id = farm.submit(job);
    farm.wait_succeeded(&id, 300);
    let took = t.elapsed();
    stop.store(true, Ordering::Relaxed);
    let ends = liar.join().unwrap();
    farm.assert_result(
        &id,
        &reference,
        &format!("the liar changed result.json of {}", job.display()),
    );
    (ends, took)
}

/// The lie where the documented policy checks nothing: honest on the
/// answers it believes checked, made up (or one ulp off) on the others.
/// Counts the lies it sends in `lies`.
fn evader(
    ulp: bool,
    lies: Arc<std::sync::atomic::AtomicUsize>,
) -> impl FnMut(&proto::Task, Turn) -> Reply + Send + 'static {
    move |task, turn| {
        if believed_checked(turn) {
            return Reply::Answer(honest(task));
        }
        lies.fetch_add(1, Ordering::Relaxed);
        Reply::Answer(if ulp { one_ulp_off(task) } else { made_up() })
    }
}

/// Runs `job` against an evader and checks that it lied and was
/// quarantined, result.json being the embedded run's (`run_against`).
fn evade(farm: &mut Farm, job: &Path, ulp: bool) -> (Vec<tonic::Code>, Duration, usize) {
    let lies = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let (ends, took) = run_against(farm, job, evader(ulp, lies.clone()));
    let lies = lies.load(Ordering::Relaxed);
    assert!(lies > 0, "the evader told no lie: the test shows nothing");
    assert!(
        ends.contains(&tonic::Code::PermissionDenied),
        "the liar was not quarantined: {ends:?}"
    );
    (ends, took, lies)
}

/// A worker honest on the first 4 answers of each session and on every
/// 50th, lying on all others, put 388 lies into a job (ratio 0.999 where
/// the embedded run gives 0.1226). Now its lies are held unconfirmed until
/// a secret random recheck of its answers, which catches it; its answers
/// are thrown away and recomputed, and result.json is the embedded run's.
#[test]
fn a_liar_honest_exactly_where_the_docs_say_checks_are_changes_nothing() {
    for store in stores() {
        eprintln!("== {store:?}");
        let _serial = serial();
        let mut farm = farm_with_an_honest_worker(store);
        let job = quick_job_with_seed(farm.dir.path(), 1);
        let (_, _, lies) = evade(&mut farm, &job, false);
        eprintln!("{lies} lies told, none in result.json");
    }
}

/// Lies of one ulp, told only where the documented policy does not check,
/// were never caught; they are now, since a recheck compares bit for bit.
#[test]
fn a_liar_one_ulp_off_where_unchecked_changes_nothing() {
    let _serial = serial();
    let mut farm = farm_with_an_honest_worker(Store::Sqlite);
    let job = quick_job_with_seed(farm.dir.path(), 2);
    evade(&mut farm, &job, true);
}

/// The evader against a job whose islands advance on their own (issue 39:
/// three islands, successive halving, a migration every other generation,
/// so that batches of different islands and generations are out at once
/// and a quarantine throws away answers that islands ahead already used):
/// result.json is the embedded run's, whose islands go one batch at a time.
#[test]
fn a_liar_against_islands_that_advance_on_their_own_changes_nothing() {
    let _serial = serial();
    let mut farm = farm_with_an_honest_worker(Store::Sqlite);
    let text = std::fs::read_to_string(quick_job_with_seed(farm.dir.path(), 3)).unwrap();
    assert!(
        text.contains("[ga]\npopulation = 40\n"),
        "the quick job's [ga] moved"
    );
    let job = farm.dir.path().join("planar3-limits-islands.toml");
    std::fs::write(
        &job,
        text.replace(
            "[ga]\npopulation = 40\n",
            "[ga]\npopulation = 40\nislands = 3\nmigration_interval = 2\npromoted_fraction = 0.5\n",
        ),
    )
    .unwrap();
    evade(&mut farm, &job, true);
}

/// The evasion test of issue 37 over 20 job seeds (each a fresh farm, so
/// also 20 draws of the coordinator's secret audit stream): result.json is
/// the embedded run's every time, for made-up lies and for one-ulp lies in
/// turn (about 30 s).
#[test]
fn evasion_in_twenty_seeds_changes_nothing() {
    let _serial = serial();
    for seed in 1..=20 {
        eprintln!("== seed {seed}");
        let mut farm = farm_with_an_honest_worker(Store::Sqlite);
        let job = quick_job_with_seed(farm.dir.path(), seed);
        let (ends, took, lies) = evade(&mut farm, &job, seed % 2 == 0);
        eprintln!("   {took:?}, {lies} lies, liar's sessions ended {ends:?}");
    }
}

/// One lie per session and a reconnect: 683 sessions in 40 s, and the job
/// stayed at generation 0 (each caught lie withdrew every task of the
/// job). Now the first caught lie quarantines the identity, later sessions
/// are refused with PERMISSION_DENIED, only the liar's answers are redone,
/// and the job ends in about the time the honest worker alone needs.
#[test]
fn a_liar_that_reconnects_after_each_lie_is_refused_and_stalls_nothing() {
    let _serial = serial();
    // The baseline: the honest worker alone.
    let (baseline, job) = {
        let mut farm = farm_with_an_honest_worker(Store::Sqlite);
        let job = quick_job_with_seed(farm.dir.path(), 3);
        let job = {
            let keep = std::env::temp_dir().join(format!("ftw-liars-{}.toml", std::process::id()));
            std::fs::copy(&job, &keep).unwrap();
            keep
        };
        farm.start_worker_as(2, HONEST.1);
        let t = Instant::now();
        let id = farm.submit(&job);
        farm.wait_succeeded(&id, 300);
        (t.elapsed(), job)
    };
    let mut farm = farm_with_an_honest_worker(Store::Sqlite);
    let (ends, took) = run_against(&mut farm, &job, |task, turn| {
        if believed_checked(turn) {
            Reply::Answer(honest(task))
        } else {
            Reply::AnswerAndReconnect(made_up())
        }
    });
    let _ = std::fs::remove_file(&job);
    eprintln!("baseline {baseline:?}, with the liar {took:?}; its sessions ended {ends:?}");
    assert_eq!(
        ends.last(),
        Some(&tonic::Code::PermissionDenied),
        "the liar's last session was not refused: {ends:?}"
    );
    assert!(
        farm.metric("ftw_worker_sessions_refused_total")
            .unwrap_or(0.0)
            >= 1.0
            || ends
                .iter()
                .filter(|c| **c == tonic::Code::PermissionDenied)
                .count()
                == 1,
        "no session refused: {ends:?}"
    );
    assert!(
        took < baseline * 2 + Duration::from_secs(10),
        "the liar stalled the job: {took:?} against {baseline:?} alone"
    );
}

/// A worker holding the worker token answered with made-up sizes and the
/// job SUCCEEDED with ratio 0.999. Its identity is now quarantined and its
/// lies thrown away; the honest worker (of its own identity) is not.
#[test]
fn a_lying_worker_is_caught_quarantined_and_changes_nothing() {
    for store in stores() {
        eprintln!("== {store:?}");
        let _serial = serial();
        let mut farm = farm_with_an_honest_worker(store);
        run_against(
            &mut farm,
            &quick_job_file(),
            |_, _| Reply::Answer(made_up()),
        );
        assert!(
            farm.metric("ftw_workers_quarantined_total").unwrap_or(0.0) >= 1.0,
            "the liar was not quarantined"
        );
    }
}

/// Workers without credentials share the identity of their address: a
/// liar among them costs them their sessions too (docs/farm.md says so,
/// and that each worker should have a credential). The honest worker here
/// shares the liar's address and token: the job still succeeds with the
/// embedded result once an honest worker of another identity joins.
#[test]
fn workers_behind_one_address_without_credentials_share_the_liars_quarantine() {
    let _serial = serial();
    let mut farm = farm_with_an_honest_worker(Store::Sqlite);
    let stop = Arc::new(AtomicBool::new(false));
    let liar = fake_worker(&farm, 64, lie, stop.clone());
    std::thread::sleep(Duration::from_millis(500));
    let shared = farm.start_worker(2);
    let id = farm.submit(&quick_job_file());
    // The shared-address worker is closed with the liar and exits.
    let deadline = Instant::now() + Duration::from_secs(60);
    let exited = loop {
        if let Some(st) = farm.workers[shared].child.try_wait().unwrap() {
            break st;
        }
        assert!(
            Instant::now() < deadline,
            "the worker sharing the liar's address was not closed"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(!exited.success(), "a quarantined worker exits with failure");
    farm.start_worker_as(2, HONEST.1);
    farm.wait_succeeded(&id, 180);
    stop.store(true, Ordering::Relaxed);
    let _ = liar.join();
    farm.assert_result(
        &id,
        &embedded(&quick_job_file()),
        "the lying worker changed result.json",
    );
}

/// A bad credentials file stops the coordinator at start with the setting
/// and the line named; a credential opens a worker session without the
/// shared token, and a session opened too often is RESOURCE_EXHAUSTED.
#[test]
fn credentials_are_checked_at_start_and_sessions_are_rate_limited() {
    let _serial = serial();
    let mut farm = Farm::new(Some("s3cret-s3cret-s3cret"));
    farm.with_worker_credentials(&[("w1", "short")]);
    let out = farm
        .command(&["coordinator", "--listen", "127.0.0.1:0", "--data"])
        .arg(farm.dir.path().join("data"))
        .env("FTW_WORKER_CREDENTIALS", farm.credentials.as_ref().unwrap())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("FTW_WORKER_CREDENTIALS: line 1: the token of `w1` must be at least"),
        "{err}"
    );
    farm.with_worker_credentials(&[HONEST]);
    farm.start_coordinator();
    // A credential alone opens sessions; beyond the burst they are refused
    // until the bucket refills.
    let stop = Arc::new(AtomicBool::new(false));
    let peers: Vec<_> = (0..ftw_farm::SESSION_BURST as usize + 4)
        .map(|_| {
            fake_peer(
                &farm,
                Peer {
                    token: Some(HONEST.1.to_string()),
                    ..Peer::of(1)
                },
                |t, _| Reply::AnswerAndReconnect(honest(t)),
                stop.clone(),
            )
        })
        .collect();
    std::thread::sleep(Duration::from_secs(2));
    stop.store(true, Ordering::Relaxed);
    let ends: Vec<tonic::Code> = peers.into_iter().flat_map(|p| p.join().unwrap()).collect();
    assert!(
        ends.contains(&tonic::Code::ResourceExhausted),
        "no session refused beyond the burst: {ends:?}"
    );
    assert!(
        !ends.contains(&tonic::Code::Unauthenticated),
        "a credential was refused: {ends:?}"
    );
    assert!(
        farm.metric("ftw_worker_sessions_refused_total")
            .unwrap_or(0.0)
            >= 1.0
    );
    // The honest worker with its credential still gets work.
    farm.start_worker_as(2, HONEST.1);
    let id = farm.submit(&quick_job_file());
    farm.wait_succeeded(&id, 120);
}

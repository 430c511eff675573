//! What only the PostgreSQL store shows: its digests are checked on read
//! against a row changed behind its back, its ids survive reopening, and a
//! server that cannot be reached is [`StoreError::Unavailable`] (which
//! pauses jobs), not a failure. The rules every store keeps are tested
//! against it in `store/mod.rs`.

use super::*;
use crate::store::JobStore;
use ftw_designer::{Chromosome, FitnessRecord, GenerationStats, Scored};
use ftw_spec::Format;
use ftw_workspace::EstimatorSettings;

fn state(generation: u64) -> GenerationState {
    let c = Chromosome::new(vec![0.5, -0.25]);
    GenerationState {
        generation,
        population: vec![c.clone()],
        fitnesses: vec![0.5],
        best: Scored {
            chromosome: c,
            fitness: 0.5,
            record: None,
        },
        stall: 0,
        history: vec![GenerationStats {
            generation,
            best: 0.5,
            mean: 0.5,
        }],
        restarted_at: Vec::new(),
        archive: Vec::new(),
        archive_fitnesses: Vec::new(),
        island_restarts: Vec::new(),
    }
}

fn new_job() -> NewJob<'static> {
    NewJob {
        name: "t",
        spec: "seed = 1",
        format: Format::Toml,
        seed: u64::MAX,
        max_generations: 10,
    }
}

/// A fresh store and its URL, or `None` when PostgreSQL is skipped.
fn fresh(label: &str) -> Option<(PostgresStore, String)> {
    let url = testing::fresh_database(label)?;
    Some((PostgresStore::open(&url).unwrap(), url))
}

/// Runs `sql` on the database `url` behind the store's back.
fn tamper(url: &str, sql: &str) {
    let (url, sql) = (url.to_string(), sql.to_string());
    std::thread::spawn(move || {
        let mut c = postgres::Client::connect(&url, postgres::NoTls).unwrap();
        assert_eq!(c.execute(sql.as_str(), &[]).unwrap(), 1, "{sql}");
    })
    .join()
    .unwrap();
}

#[test]
fn a_record_changed_behind_the_store_is_data_loss_naming_the_job() {
    let Some((store, url)) = fresh("tamper") else {
        return;
    };
    let job = store.insert_job(new_job()).unwrap();
    assert_eq!(store.job(&job.id).unwrap().unwrap().seed, u64::MAX);
    store.save_generation(&job.id, &state(0)).unwrap();
    let s = EstimatorSettings::for_task(ftw_kinematics::TaskKind::PlanarPosition);
    let rec = FitnessRecord {
        s_f: 0.5,
        s_0max: 1.0,
        ratio: 0.5,
    };
    store
        .save_evaluations(&job.id, &[(EvaluationKey::new(&[1.0], &s, &s), Ok(rec))])
        .unwrap();
    let files = [("result.json".to_string(), "{\"ratio\":0.5}\n".to_string())];
    let verified = Verified {
        ratio: 0.5,
        fidelity: "grid 0.05".into(),
    };
    assert!(store.finish_job(&job.id, &files, &verified).unwrap());
    // One changed byte in each kind of record.
    tamper(
        &url,
        "UPDATE generations SET state = replace(state, '0.5', '0.6')",
    );
    tamper(
        &url,
        "UPDATE evaluations SET result = replace(result, '0.5', '0.6')",
    );
    tamper(&url, "UPDATE results SET content = convert_to(replace(convert_from(content, 'UTF8'), '0.5', '0.6'), 'UTF8')");
    tamper(&url, "UPDATE jobs SET seed = 7");
    let loss = |e: StoreError| match e {
        StoreError::DataLoss { what, job } => format!("{what} of {job}"),
        other => panic!("not data loss: {other}"),
    };
    assert_eq!(
        loss(store.last_generation(&job.id).unwrap_err()),
        "generation 0 of job-1"
    );
    assert!(loss(store.evaluations(&job.id).unwrap_err()).starts_with("evaluation "));
    assert_eq!(
        loss(store.results(&job.id).unwrap_err()),
        "result file result.json of job-1"
    );
    assert_eq!(
        loss(store.job(&job.id).unwrap_err()),
        "the stored row of job-1"
    );
    assert_eq!(loss(store.jobs().unwrap_err()), "the stored row of job-1");
    assert!(
        store.delete_job(&job.id).is_err(),
        "a damaged row is not deleted"
    );
}

#[test]
fn ids_survive_reopening_and_deleting() {
    let Some((store, url)) = fresh("reopen") else {
        return;
    };
    let a = store.insert_job(new_job()).unwrap();
    store.save_generation(&a.id, &state(4)).unwrap();
    assert!(store.set_state(&a.id, JobState::Cancelled, "").unwrap());
    let b = store.insert_job(new_job()).unwrap();
    assert!(store.set_state(&b.id, JobState::Cancelled, "").unwrap());
    assert!(store.delete_job(&b.id).unwrap());
    drop(store);
    let store = PostgresStore::open(&url).unwrap();
    assert_eq!(store.last_generation(&a.id).unwrap(), Some(state(4)));
    assert_eq!(store.job(&a.id).unwrap().unwrap().generations_done, 5);
    assert_eq!(store.insert_job(new_job()).unwrap().id, "job-3");
}

#[test]
fn a_database_without_ftw_meta_but_with_jobs_is_refused() {
    let Some(url) = testing::fresh_database("foreign") else {
        return;
    };
    let u = url.clone();
    std::thread::spawn(move || {
        let mut c = postgres::Client::connect(&u, postgres::NoTls).unwrap();
        c.batch_execute("CREATE TABLE jobs (x INTEGER)").unwrap();
    })
    .join()
    .unwrap();
    let e = PostgresStore::open(&url).err().expect("refused");
    assert!(e.to_string().contains("not an ftw job store"), "{e}");
}

#[test]
fn a_server_that_cannot_be_reached_is_unavailable_not_a_failure() {
    // A port nothing listens on: bound, then closed.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let e = PostgresStore::open(&format!("postgres://postgres@127.0.0.1:{port}/ftw"))
        .err()
        .expect("no server");
    assert!(matches!(e, StoreError::Unavailable(_)), "{e:?}");
    assert!(e.pauses_jobs());
    assert!(e.to_string().contains("cannot connect"), "{e}");
}

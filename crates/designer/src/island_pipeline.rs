//! Islands that advance on their own: with an evaluator whose batches are
//! worth overlapping ([`Evaluator::concurrent`], the farm), each island of a
//! run ([`crate::islands`]) breeds and scores its next generation as soon as
//! its own generation is scored and, at a migration, the island before it
//! has scored the generation its migrant comes from. No island waits for
//! the slowest island of a generation, or for the round trip of another
//! island's batch: while one island waits for its answers, the others' tasks
//! keep the workers busy.
//!
//! The run stays the island model of [`crate::islands::next_islands`] bit
//! for bit. A generation that restarts an island (`ga.island_restart_interval`)
//! reads every island's generation before it (the weakest is chosen among
//! all), so there every island waits for the slowest. An island's next generation is a pure function of its own
//! scored generation and of its migrant ([`breed_island`]), so the order in
//! which islands finish changes no chromosome. What is global (the run's
//! best and its stall count, the stop rule, a restart, the switch from the
//! screening fidelity, the [`Observer`]) is applied here, on the calling
//! thread, to each whole generation in order, as the one-batch loop applies
//! it. An island may run at most [`LOOKAHEAD`] generation ahead of the
//! run's last whole one; when that generation ends the run (a stop, a
//! restart, a cancel), what was scored ahead is thrown away. The fitness
//! cache counts each distinct evaluation once, when its generation is taken
//! in ([`FitnessCache::absorb`]), so a result's `evaluations` is the
//! one-batch loop's too.

use crate::chromosome::{Chromosome, EvalKey};
use crate::evaluator::{EvalError, Evaluation, Evaluator, FitnessCache};
use crate::generation::{GenerationState, IslandRestart};
use crate::genes::GeneSpace;
use crate::islands::{
    breed_island, island_restart_after, migrant_from, migrates, receives_migrant, restarted_island,
    restarts_island,
};
use crate::observer::Observer;
use crate::scoring::{advance, Scores, Scoring};
use crate::seeding::Seeder;
use crate::settings::GaSettings;
use ftw_workspace::EstimatorSettings;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::ops::Range;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::{mpsc, PoisonError, RwLock};

/// How many generations an island may be scored ahead of the run's last
/// whole generation, besides the one being finished. One: an island that
/// finished generation `t + 1` breeds `t + 2` while the others finish
/// `t + 1`, and waits for generation `t + 1` to end before it breeds
/// `t + 3`, so at most one generation's work is thrown away at a stop.
pub const LOOKAHEAD: u64 = 1;

/// The run the islands belong to.
pub(crate) struct IslandRun<'a> {
    pub(crate) space: &'a GeneSpace,
    pub(crate) settings: &'a GaSettings,
    pub(crate) seed: u64,
    /// The job's seeder, for the islands that restart.
    pub(crate) seeder: &'a (dyn Seeder + Sync),
    pub(crate) scoring: &'a Scoring<'a>,
    pub(crate) islands: &'a [Range<usize>],
    /// `ga.shift_grid`: how the run's best follows its champions.
    pub(crate) shift: bool,
    /// Whether the generation after a state is bred from it as usual (not
    /// the stop, a restart or the switch from the screening fidelity).
    pub(crate) breeds_next: &'a (dyn Fn(&GenerationState) -> bool + Sync),
}

/// Where [`advance_islands`] gave the run back.
pub(crate) enum Advanced {
    /// At a generation whose successor is not bred as usual: the caller's
    /// loop applies its rule (a stop, a restart, the switch).
    Until(GenerationState),
    /// The observer stopped the run at this generation.
    Cancelled(GenerationState),
}

/// An island's generation to breed and score.
struct Task {
    generation: u64,
    population: Vec<Chromosome>,
}

/// An island's scored generation, with what it evaluated (in order).
struct Scored {
    island: usize,
    generation: u64,
    population: Vec<Chromosome>,
    scores: Scores,
    fresh: Vec<(EvalKey, Evaluation)>,
}

/// The generations after `state` (whose successor the caller has checked
/// is bred as usual), island by island on `evaluator` from one thread per
/// island, each whole generation applied in order (the run's best,
/// `observer`) until one whose successor is not bred as usual, or the
/// observer's stop. At least one generation is run.
pub(crate) fn advance_islands(
    run: &IslandRun<'_>,
    evaluator: &(dyn Evaluator + Sync),
    cache: &mut FitnessCache,
    state: GenerationState,
    observer: &mut dyn Observer,
) -> Advanced {
    let k = run.islands.len();
    let shared = RwLock::new(std::mem::take(cache));
    let (state, cancelled) = std::thread::scope(|scope| {
        let mut state = state;
        let (done_tx, done_rx) = mpsc::channel::<std::thread::Result<Scored>>();
        let mut tasks = Vec::with_capacity(k);
        for i in 0..k {
            let (tx, rx) = mpsc::channel::<Task>();
            tasks.push(tx);
            let (done_tx, shared) = (done_tx.clone(), &shared);
            scope.spawn(move || island_worker(run, i, evaluator, shared, rx, done_tx));
        }
        drop(done_tx);
        // The scored generations not yet applied, and the last applied one
        // (what the next ones are bred from), island by island.
        let mut c = state.generation;
        let mut scored: BTreeMap<u64, Vec<Option<Scored>>> = BTreeMap::new();
        scored.insert(c, islands_of(run.islands, &state));
        let mut launched = vec![c; k];
        let mut busy = vec![false; k];
        let mut in_flight = 0usize;
        let mut stop: Option<bool> = None;
        // The island restarts decided for generations not yet applied
        // (only ever the next one: a restart reads a whole generation).
        let mut restarts: BTreeMap<u64, IslandRestart> = BTreeMap::new();
        loop {
            if stop.is_none() {
                if restarts_island(run.settings, c) && !restarts.contains_key(&(c + 1)) {
                    let last = state.island_restarts.last().copied();
                    let islands = scored.get(&c).expect("the last applied generation");
                    let fitnesses: Vec<f64> = islands
                        .iter()
                        .flat_map(|s| s.as_ref().expect("applied").scores.fitnesses.clone())
                        .collect();
                    if let Some(r) =
                        island_restart_after(run.settings, run.islands, &fitnesses, c, last)
                    {
                        restarts.insert(c + 1, r);
                    }
                }
                let latest = |g: u64| {
                    restarts
                        .range(..=g)
                        .next_back()
                        .map(|(_, r)| *r)
                        .or(state.island_restarts.last().copied())
                };
                for i in 0..k {
                    if busy[i] {
                        continue;
                    }
                    let g = launched[i] + 1;
                    let Some(population) = breed(run, &scored, c, i, g, latest(g)) else {
                        continue;
                    };
                    if tasks[i]
                        .send(Task {
                            generation: g,
                            population,
                        })
                        .is_err()
                    {
                        continue;
                    }
                    launched[i] = g;
                    busy[i] = true;
                    in_flight += 1;
                }
            }
            if in_flight == 0 {
                // Nothing ahead: a stop drained, or (never, by the launch
                // rule) no island could go on; the caller's loop goes on
                // from the last whole generation either way.
                break;
            }
            let done = match done_rx.recv() {
                Ok(Ok(done)) => done,
                Ok(Err(panic)) => {
                    drop(tasks);
                    resume_unwind(panic)
                }
                Err(_) => unreachable!("an island's thread ends only when its tasks end"),
            };
            in_flight -= 1;
            busy[done.island] = false;
            if stop.is_some() {
                continue;
            }
            let (g, i) = (done.generation, done.island);
            scored.entry(g).or_insert_with(|| empty(k))[i] = Some(done);
            while scored
                .get(&(c + 1))
                .is_some_and(|islands| islands.iter().all(Option::is_some))
            {
                let whole = scored.get_mut(&(c + 1)).expect("checked");
                state = apply(run, &shared, state, c + 1, whole);
                state.island_restarts.extend(restarts.remove(&(c + 1)));
                c += 1;
                scored.retain(|&t, _| t >= c);
                if observer.generation(&state).is_break() {
                    stop = Some(true);
                } else if !(run.breeds_next)(&state) {
                    stop = Some(false);
                }
                if stop.is_some() {
                    break;
                }
            }
        }
        drop(tasks);
        (state, stop == Some(true))
    });
    *cache = shared.into_inner().unwrap_or_else(PoisonError::into_inner);
    match cancelled {
        true => Advanced::Cancelled(state),
        false => Advanced::Until(state),
    }
}

/// `k` islands of a generation, none scored yet.
fn empty(k: usize) -> Vec<Option<Scored>> {
    (0..k).map(|_| None).collect()
}

/// The islands of an applied generation, as scored ones to breed from.
fn islands_of(islands: &[Range<usize>], state: &GenerationState) -> Vec<Option<Scored>> {
    islands
        .iter()
        .enumerate()
        .map(|(i, r)| {
            Some(Scored {
                island: i,
                generation: state.generation,
                population: state.population[r.clone()].to_vec(),
                scores: Scores {
                    fitnesses: state.fitnesses[r.clone()].to_vec(),
                    records: vec![None; r.len()],
                },
                fresh: Vec::new(),
            })
        })
        .collect()
}

/// Island `i`'s generation `g`, bred, when it may be scored now: `g` is the
/// generation after the last applied one `c` (checked by the caller, or
/// after the generation applied last, by [`IslandRun::breeds_next`]), or
/// up to [`LOOKAHEAD`] beyond it where it is a search generation before the
/// cap and restarts no island (a restart reads the whole generation before
/// it); its own generation `g - 1` is scored; and at a migration, so is the
/// island before it, unless `i` is the island restarted last (`latest`, the
/// latest island restart up to `g`), which then gets no migrant, or the
/// island that restarts in `g`, which is a fresh population.
fn breed(
    run: &IslandRun<'_>,
    scored: &BTreeMap<u64, Vec<Option<Scored>>>,
    c: u64,
    i: usize,
    g: u64,
    latest: Option<IslandRestart>,
) -> Option<Vec<Chromosome>> {
    let ahead = g > c + 1;
    let restarts = restarts_island(run.settings, g - 1);
    if g > c + 1 + LOOKAHEAD
        || (ahead
            && (restarts || g <= run.scoring.screening || g >= run.settings.max_generations as u64))
    {
        return None;
    }
    let k = run.islands.len();
    if restarts && latest.is_some_and(|r| r.generation == g && r.island == i) {
        let len = run.islands[i].len();
        return Some(restarted_island(
            run.space,
            run.settings,
            run.seed,
            g,
            len,
            run.seeder,
        ));
    }
    let before = scored.get(&(g - 1))?;
    let own = before[i].as_ref()?;
    let migrant = match migrates(run.settings, g - 1) && receives_migrant(i, latest) {
        true => {
            let from = before[(i + k - 1) % k].as_ref()?;
            Some(migrant_from(&from.population, &from.scores.fitnesses))
        }
        false => None,
    };
    Some(breed_island(
        run.space,
        run.settings,
        run.seed,
        i,
        (&own.population, &own.scores.fitnesses),
        migrant,
        g - 1,
    ))
}

/// Generation `g`, every island scored, applied to the run: its
/// evaluations taken into the cache (island by island), its state from
/// `state` as the one-batch loop makes it.
fn apply(
    run: &IslandRun<'_>,
    shared: &RwLock<FitnessCache>,
    state: GenerationState,
    g: u64,
    whole: &mut [Option<Scored>],
) -> GenerationState {
    let n = run.islands.last().map_or(0, |r| r.end);
    let mut population = Vec::with_capacity(n);
    let mut scores = Scores {
        fitnesses: Vec::with_capacity(n),
        records: Vec::with_capacity(n),
    };
    {
        let mut cache = shared.write().unwrap_or_else(PoisonError::into_inner);
        for island in whole.iter_mut() {
            let s = island.as_mut().expect("a whole generation");
            for (key, e) in s.fresh.drain(..) {
                cache.absorb(key, e);
            }
            population.extend(s.population.iter().cloned());
            scores.fitnesses.extend_from_slice(&s.scores.fitnesses);
            scores.records.extend_from_slice(&s.scores.records);
        }
    }
    advance(Some(state), g, population, scores, run.shift)
}

/// One island's thread: scores each task's generation through the run's
/// cache and the island's own results of the generations not yet applied,
/// and sends it back (a panic is sent back too, to be raised on the run's
/// thread).
fn island_worker(
    run: &IslandRun<'_>,
    i: usize,
    evaluator: &(dyn Evaluator + Sync),
    shared: &RwLock<FitnessCache>,
    tasks: mpsc::Receiver<Task>,
    done: mpsc::Sender<std::thread::Result<Scored>>,
) {
    // The island's results by key, with the generation that evaluated them.
    let mut own: HashMap<EvalKey, (u64, Evaluation)> = HashMap::new();
    for task in tasks {
        let g = task.generation;
        // Generation g - 2 and older are applied (the launch rule), so
        // their results are in the run's cache.
        own.retain(|_, (t, _)| *t + 1 >= g);
        let out = catch_unwind(AssertUnwindSafe(|| {
            let mut fresh = Vec::new();
            // The island is the whole population its halving sees.
            let whole = std::iter::once(0..task.population.len()).collect::<Vec<_>>();
            let scores = run.scoring.score(
                &mut |s, batch| {
                    evaluate_island(evaluator, shared, &mut own, &mut fresh, g, s, batch)
                },
                g,
                &task.population,
                &whole,
                false,
            );
            Scored {
                island: i,
                generation: g,
                population: task.population,
                scores,
                fresh,
            }
        }));
        if done.send(out).is_err() {
            break;
        }
    }
}

/// Results for `batch` in batch order, as [`FitnessCache::evaluate_at`]
/// gives them: from the run's cache or the island's own results where
/// known, the rest (each distinct key once) from `evaluator` as
/// generation `g`'s, recorded in `fresh` and `own`.
fn evaluate_island(
    evaluator: &(dyn Evaluator + Sync),
    shared: &RwLock<FitnessCache>,
    own: &mut HashMap<EvalKey, (u64, Evaluation)>,
    fresh: &mut Vec<(EvalKey, Evaluation)>,
    g: u64,
    settings: &EstimatorSettings,
    batch: &[Chromosome],
) -> Vec<Evaluation> {
    let keys: Vec<EvalKey> = batch.iter().map(|c| c.key(settings)).collect();
    let mut known: HashMap<EvalKey, Evaluation> = HashMap::new();
    let mut todo: Vec<usize> = Vec::new();
    {
        let cache = shared.read().unwrap_or_else(PoisonError::into_inner);
        let mut queued: HashSet<&EvalKey> = HashSet::new();
        for (i, k) in keys.iter().enumerate() {
            if known.contains_key(k) || queued.contains(k) {
                continue;
            }
            match cache.get(k).or_else(|| own.get(k).map(|(_, e)| e)) {
                Some(e) => {
                    known.insert(k.clone(), e.clone());
                }
                None => {
                    queued.insert(k);
                    todo.push(i);
                }
            }
        }
    }
    if !todo.is_empty() {
        let requests: Vec<Chromosome> = todo.iter().map(|&i| batch[i].clone()).collect();
        let results = evaluator.evaluate_in(g, settings, &requests);
        for (&i, r) in todo.iter().zip(results) {
            fresh.push((keys[i].clone(), r.clone()));
            if r.as_ref().err().is_none_or(EvalError::is_permanent) {
                own.insert(keys[i].clone(), (g, r.clone()));
            }
            known.insert(keys[i].clone(), r);
        }
    }
    keys.iter()
        .map(|k| {
            known.get(k).cloned().unwrap_or_else(|| {
                Err(EvalError::Unavailable(
                    "evaluator returned too few results".to_string(),
                ))
            })
        })
        .collect()
}

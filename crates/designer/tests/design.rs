//! End-to-end properties of the designer on small planar jobs at a coarse grid.

use ftw_designer::{
    DesignResult, Designer, Fidelity, FidelityPlan, GaSettings, GeneSpace, GenerationState, Polish,
    RayonEvaluator, Tallied,
};
use ftw_kinematics::{DhRobot, TaskKind};
use ftw_workspace::{Arc, EstimatorSettings, Robot};
use std::ops::ControlFlow;

fn coarse() -> EstimatorSettings {
    EstimatorSettings {
        grid: 0.1,
        orientations: 1,
        orientation_seed: 0,
        grid_shift: [0.0, 0.0],
    }
}

/// The fidelity plan of a run at [`coarse`] (every job here is planar).
fn plan() -> FidelityPlan {
    FidelityPlan::new(coarse(), TaskKind::PlanarPosition)
}

/// Limits of the fixed planar robot L = [1, 1, 1] (5 free genes).
fn limits_job() -> GeneSpace {
    let robot = Robot::new(
        DhRobot::planar(&[1.0, 1.0, 1.0]),
        TaskKind::PlanarPosition,
        vec![Arc::FULL; 3],
        Robot::all_joints(3),
    )
    .unwrap();
    GeneSpace::for_limits_of(&robot).unwrap()
}

/// Lengths (total 3) and limits of a planar 3-link arm (8 genes).
fn lengths_job() -> GeneSpace {
    GeneSpace::new(3, TaskKind::PlanarPosition)
        .unwrap()
        .with_total_length(3.0)
        .unwrap()
}

fn small(max_generations: usize) -> GaSettings {
    GaSettings {
        population: Some(30),
        max_generations,
        stall_generations: 50,
        refine_max_evaluations: 40,
        ..GaSettings::default()
    }
}

/// The GA and its refinement alone (no re-ranking, no screening).
fn run(space: &GeneSpace, settings: GaSettings, seed: u64) -> DesignResult {
    let designer = Designer::new(space.clone(), settings, seed).unwrap();
    designer.search(&RayonEvaluator::new(space.clone(), coarse()), |_| {
        ControlFlow::Continue(())
    })
}

/// The design run (the re-ranking at the verification fidelity, and the
/// settings' screening and halving).
fn verified_run(space: &GeneSpace, settings: GaSettings) -> DesignResult {
    Designer::new(space.clone(), settings, 5).unwrap().run(
        &RayonEvaluator::new(space.clone(), coarse()),
        &mut |_: &GenerationState| ControlFlow::Continue(()),
    )
}

/// The design run of `d` with `evaluator`, stopped after generation
/// `stop_at` (if given), keeping that generation's state as JSON in `saved`.
fn screened_run(
    d: Designer,
    evaluator: &dyn ftw_designer::Evaluator,
    stop_at: Option<u64>,
    saved: &mut Option<String>,
) -> DesignResult {
    d.run(evaluator, &mut |s: &GenerationState| {
        if Some(s.generation) == stop_at {
            *saved = Some(serde_json::to_string(s).unwrap());
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
}

fn bits(r: &DesignResult) -> Vec<u64> {
    let mut v: Vec<u64> = r
        .best
        .chromosome
        .genes
        .iter()
        .map(|g| g.to_bits())
        .collect();
    v.push(r.best.fitness.to_bits());
    for h in &r.history {
        v.push(h.best.to_bits());
        v.push(h.mean.to_bits());
    }
    for c in &r.last.population {
        v.extend(c.genes.iter().map(|g| g.to_bits()));
    }
    v
}

#[test]
fn same_seed_gives_bit_identical_results() {
    let space = limits_job();
    let a = run(&space, small(4), 42);
    let b = run(&space, small(4), 42);
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a, b);
    let c = run(&space, small(4), 43);
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn one_and_two_rayon_threads_give_identical_results() {
    let space = limits_job();
    let in_pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run(&space, small(4), 7))
    };
    assert_eq!(bits(&in_pool(1)), bits(&in_pool(2)));
}

#[test]
fn resume_from_saved_state_equals_uninterrupted_run() {
    let space = limits_job();
    let settings = small(5);
    let full = run(&space, settings, 5);

    // Interrupt after generation 2, persist the state as JSON, resume in a new designer.
    let mut saved: Option<String> = None;
    let interrupted = Designer::new(space.clone(), settings, 5).unwrap().search(
        &RayonEvaluator::new(space.clone(), coarse()),
        |s: &GenerationState| {
            if s.generation == 2 {
                saved = Some(serde_json::to_string(s).unwrap());
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
    );
    assert_eq!(interrupted.stop, ftw_designer::StopReason::Cancelled);
    let state: GenerationState = serde_json::from_str(&saved.unwrap()).unwrap();
    let resumed = Designer::new(space.clone(), settings, 5)
        .unwrap()
        .resume(state)
        .unwrap()
        .search(&RayonEvaluator::new(space.clone(), coarse()), |_| {
            ControlFlow::Continue(())
        });
    assert_eq!(bits(&resumed), bits(&full));
    assert_eq!(resumed.history, full.history);
    assert_eq!(resumed.best, full.best);
}

#[test]
fn limits_of_fixed_planar_robot_improve_over_generations() {
    let space = limits_job();
    let r = run(&space, small(6), 1);
    let first = r.history[0].best;
    let last = r.history.last().unwrap().best;
    assert_eq!(r.history.len(), 6);
    assert!(last > first, "best {first} -> {last}");
    assert!(
        r.history.windows(2).all(|w| w[1].best >= w[0].best),
        "elitism keeps the best"
    );
    assert!(r.best.fitness >= r.ga_best.fitness);
    assert!(r.best.fitness > 0.0 && r.best.fitness <= 1.0);
    let record = r.best.record.unwrap();
    assert!((record.ratio - r.best.fitness).abs() < 1e-15);
}

#[test]
fn lengths_with_fixed_total_improve_and_keep_the_total() {
    let space = lengths_job();
    let r = run(&space, small(6), 3);
    let first = r.history[0].best;
    let last = r.history.last().unwrap().best;
    assert!(last > first, "best {first} -> {last}");
    let robot = space.decode(&r.best.chromosome.genes).unwrap();
    let total: f64 = robot.kinematics().lengths().iter().sum();
    assert!((total - 3.0).abs() < 1e-9, "total length {total}");
}

#[test]
fn stall_rule_stops_the_run() {
    let space = limits_job();
    let settings = GaSettings {
        stall_generations: 1,
        max_generations: 50,
        refine_max_evaluations: 0,
        ..small(50)
    };
    let r = run(&space, settings, 9);
    assert_eq!(r.stop, ftw_designer::StopReason::Stalled);
    assert!(r.history.len() < 50);
    assert_eq!(r.last.stall, 1);
}

/// The design run's result is at least as good at the verification
/// fidelity as the GA's own best (the re-ranking starts from the best of
/// the top designs there, and a refinement the verifier disagrees with is
/// dropped), the re-ranking is recorded, and the run is deterministic.
#[test]
fn a_verified_run_is_at_least_as_good_as_the_gas_best_at_the_verification_fidelity() {
    let space = lengths_job();
    let fine = plan().verification;
    assert_eq!(fine.grid, 0.025);
    let verifier = RayonEvaluator::new(space.clone(), fine);
    let run_verified = || verified_run(&space, small(6));
    let r = run_verified();
    let rr = r.reranking.clone().expect("the re-ranking is recorded");
    assert_eq!(rr.candidates, 8);
    assert_eq!(
        rr.search_fitness[0], r.ga_best.fitness,
        "the GA's best first"
    );
    let at_fine = |c: &ftw_designer::Chromosome| verifier.evaluate_one(c).map_or(0.0, |e| e.ratio);
    let ga_best = at_fine(&r.ga_best.chromosome);
    let result = at_fine(&r.best.chromosome);
    assert_eq!(rr.verified_fitness[0], ga_best);
    assert!(
        result >= ga_best,
        "verified {result} below the GA's best's {ga_best}"
    );
    assert_eq!(bits(&r), bits(&run_verified()), "deterministic");
    // Off with rerank = 0: the plain run's result.
    let off = GaSettings {
        rerank: 0,
        ..small(6)
    };
    let plain = verified_run(&space, off);
    assert!(plain.reranking.is_none());
    assert_eq!(bits(&plain), bits(&run(&space, off, 5)));
}

/// The polish (`ga.polish = "nelder-mead"`): the same bits twice, a
/// result inside the gene bounds and never below the design before it at
/// the verification fidelity; off, nothing recorded and the run as before.
#[test]
fn a_polished_run_is_deterministic_and_never_verified_below_the_unpolished_one() {
    let space = lengths_job();
    let verifier = RayonEvaluator::new(space.clone(), plan().verification);
    let at_fine = |c: &ftw_designer::Chromosome| verifier.evaluate_one(c).map_or(0.0, |e| e.ratio);
    let on = GaSettings {
        polish: Polish::NelderMead,
        polish_starts: 3,
        polish_max_evaluations: 300,
        ..small(6)
    };
    let plain = verified_run(&space, small(6));
    assert!(plain.reranking.as_ref().unwrap().polish.is_none());
    let r = verified_run(&space, on);
    assert_eq!(bits(&r), bits(&verified_run(&space, on)), "deterministic");
    // The search is the same up to the polish.
    assert_eq!(r.ga_best.chromosome, plain.ga_best.chromosome);
    assert_eq!(r.history, plain.history);
    let p = r
        .reranking
        .as_ref()
        .unwrap()
        .polish
        .clone()
        .expect("recorded");
    assert_eq!(p.start_verified_fitness.len(), 3);
    assert!(p.candidates <= 300);
    let before = at_fine(&plain.best.chromosome);
    assert_eq!(p.start_verified_fitness[0], before);
    let after = at_fine(&r.best.chromosome);
    assert!(after >= before, "polished {after} below {before}");
    if p.kept {
        assert_eq!(after, p.verified_fitness[p.chosen]);
        assert_ne!(r.best.chromosome, plain.best.chromosome);
    } else {
        assert_eq!(r.best.chromosome, plain.best.chromosome);
    }
    for (x, g) in r.best.chromosome.genes.iter().zip(space.genes()) {
        assert!(
            (g.lo..=g.hi).contains(x),
            "{x} outside [{}, {}]",
            g.lo,
            g.hi
        );
    }
}

/// A fidelity schedule: the first generations scored by the screener (a
/// coarser grid), then the population scored again at the job's grid; the
/// run is deterministic and a run interrupted just before the switch and
/// resumed equals the uninterrupted one.
#[test]
fn a_screening_schedule_switches_fidelity_once_and_resumes_across_the_switch() {
    let space = lengths_job();
    let settings = GaSettings {
        screening_generations: 3,
        ..small(6)
    };
    let screen = plan().screening;
    assert_eq!(screen.grid, 0.2);
    let at_job = RayonEvaluator::new(space.clone(), coarse());
    let go = |d: Designer, stop_at: Option<u64>, saved: &mut Option<String>| {
        screened_run(d, &at_job, stop_at, saved)
    };
    let mut none = None;
    let full = go(
        Designer::new(space.clone(), settings, 5).unwrap(),
        None,
        &mut none,
    );
    assert_eq!(full.history.len(), 6);
    // After the switch the best is a job-fidelity fitness: the result's
    // fitness is what the job's grid gives for its design.
    assert_eq!(
        at_job
            .evaluate_one(&full.best.chromosome)
            .map(|e| e.ratio)
            .ok(),
        Some(full.best.fitness)
    );
    // Without the screening generations: another run.
    let plain = verified_run(
        &space,
        GaSettings {
            screening_generations: 0,
            ..settings
        },
    );
    assert_ne!(bits(&plain), bits(&full), "the screening changed nothing");
    let mut saved = None;
    go(
        Designer::new(space.clone(), settings, 5).unwrap(),
        Some(2),
        &mut saved,
    );
    let state: GenerationState = serde_json::from_str(&saved.unwrap()).unwrap();
    let mut none = None;
    let resumed = go(
        Designer::new(space.clone(), settings, 5)
            .unwrap()
            .resume(state)
            .unwrap(),
        None,
        &mut none,
    );
    assert_eq!(bits(&resumed), bits(&full), "resumed across the switch");
}

/// Successive halving (issue 17, multi-fidelity): each generation's
/// children are screened, only the best quarter of them and the elites are
/// scored at the job's fidelity, and the others rank below every promoted
/// chromosome. Checked against the rule written out here, on the last
/// generation, with fitnesses computed by separate evaluators; the job's
/// fidelity sees at most elites + promoted chromosomes per generation; a
/// resumed run equals the uninterrupted one; `promoted_fraction = 1` is
/// the run without halving, bit for bit.
#[test]
fn successive_halving_scores_the_best_share_at_the_jobs_fidelity() {
    let space = lengths_job();
    let settings = GaSettings {
        promoted_fraction: 0.25,
        rerank: 0,
        refine_max_evaluations: 0,
        ..small(6)
    };
    let n = 30;
    let elites = settings.elite_count(n);
    assert_eq!((elites, settings.promoted_count(n - elites)), (2, 7));
    let screener = RayonEvaluator::new(space.clone(), plan().screening);
    let at_job = RayonEvaluator::new(space.clone(), coarse());
    type Counted = Tallied<RayonEvaluator>;
    let go = |d: Designer, stop_at: Option<u64>, saved: &mut Option<String>, e: &Counted| {
        screened_run(d, e, stop_at, saved)
    };
    // Counts the chromosomes sent at each fidelity (the cache sends each
    // key once).
    let counted = || Tallied::new(at_job.clone(), plan());
    let e = counted();
    let mut none = None;
    let full = go(
        Designer::new(space.clone(), settings, 5).unwrap(),
        None,
        &mut none,
        &e,
    );
    assert_eq!(full.history.len(), 6);
    // Generation 0: 8 of 30; then at most 7 children per generation (the
    // elites were scored the generation before).
    let sent = e.evaluations(Fidelity::Search);
    assert!(
        sent <= 8 + 5 * 7,
        "{sent} chromosomes at the job's fidelity"
    );

    // The rule, on the last generation.
    let pop = &full.last.population;
    let job_fitness = |c: &ftw_designer::Chromosome| {
        at_job
            .evaluate_one(c)
            .map(|r| r.ratio)
            .unwrap_or(0.0)
            .max(0.0)
    };
    let screened: Vec<f64> = pop[elites..]
        .iter()
        .map(|c| {
            screener
                .evaluate_one(c)
                .map(|r| r.ratio)
                .unwrap_or(0.0)
                .max(0.0)
        })
        .collect();
    let mut order: Vec<usize> = (0..screened.len()).collect();
    order.sort_by(|&a, &b| screened[b].total_cmp(&screened[a]).then(a.cmp(&b)));
    let mut promoted: Vec<usize> = (0..elites).collect();
    promoted.extend(order[..7].iter().map(|&i| elites + i));
    let cap = promoted
        .iter()
        .map(|&i| job_fitness(&pop[i]))
        .fold(f64::INFINITY, f64::min);
    for (i, c) in pop.iter().enumerate() {
        let expected = if promoted.contains(&i) {
            job_fitness(c)
        } else {
            screened[i - elites].min(cap)
        };
        assert_eq!(
            full.last.fitnesses[i].to_bits(),
            expected.to_bits(),
            "chromosome {i}"
        );
    }
    // The run's best is measured at the job's fidelity.
    assert_eq!(job_fitness(&full.best.chromosome), full.best.fitness);
    assert_eq!(full.best.record.map(|r| r.ratio), Some(full.best.fitness));

    // Resumed after generation 3: the same run.
    let mut saved = None;
    go(
        Designer::new(space.clone(), settings, 5).unwrap(),
        Some(3),
        &mut saved,
        &counted(),
    );
    let state: GenerationState = serde_json::from_str(&saved.unwrap()).unwrap();
    let resumed = go(
        Designer::new(space.clone(), settings, 5)
            .unwrap()
            .resume(state)
            .unwrap(),
        None,
        &mut none,
        &counted(),
    );
    assert_eq!(bits(&resumed), bits(&full), "resumed");

    // Off is off: every chromosome at the job's fidelity, none at the
    // screening fidelity.
    let off = GaSettings {
        promoted_fraction: 1.0,
        ..settings
    };
    let unscreened = counted();
    let with_halving_off = go(
        Designer::new(space.clone(), off, 5).unwrap(),
        None,
        &mut none,
        &unscreened,
    );
    assert_eq!(unscreened.evaluations(Fidelity::Screening), 0);
    assert_eq!(bits(&with_halving_off), bits(&verified_run(&space, off)));
    assert_ne!(
        bits(&with_halving_off),
        bits(&full),
        "halving changed nothing"
    );
}

/// Every generation's state of a search alone (no re-ranking, no screening), with the
/// run.
fn run_with_states(
    space: &GeneSpace,
    settings: GaSettings,
    seed: u64,
) -> (DesignResult, Vec<GenerationState>) {
    let mut states = Vec::new();
    let r = Designer::new(space.clone(), settings, seed)
        .unwrap()
        .search(&RayonEvaluator::new(space.clone(), coarse()), |s| {
            states.push(s.clone());
            ControlFlow::Continue(())
        });
    (r, states)
}

/// The island model (issue 17): without migration, island `i` of a run is
/// the run of its size from seed `island_seed(seed, i)`, chromosome for
/// chromosome and fitness for fitness, with and without successive
/// halving (whose promotion and cap are per island); with migration, the
/// generation after a migration is the one bred from the population with
/// each island's best put in place of the next island's worst (written out
/// here); a resumed island run equals the uninterrupted one.
#[test]
fn islands_are_independent_runs_joined_by_ring_migration() {
    use ftw_designer::islands::island_seed;
    let space = lengths_job();
    let one = GaSettings {
        rerank: 0,
        refine_max_evaluations: 0,
        ..small(5)
    };
    let two = GaSettings {
        population: Some(60),
        islands: 2,
        migration_interval: 0,
        ..one
    };
    let block = |s: &GenerationState, r: std::ops::Range<usize>| {
        let mut v: Vec<u64> = s.population[r.clone()]
            .iter()
            .flat_map(|c| c.genes.iter().map(|g| g.to_bits()))
            .collect();
        v.extend(s.fitnesses[r].iter().map(|f| f.to_bits()));
        v
    };
    let whole = |s: &GenerationState| block(s, 0..s.population.len());
    let joint = run(&space, two, 5);
    for (i, r) in [(0, 0..30), (1, 30..60)] {
        let alone = run(&space, one, island_seed(5, i));
        assert_eq!(block(&joint.last, r), whole(&alone.last), "island {i}");
    }

    // Halving, island by island.
    let at_job = RayonEvaluator::new(space.clone(), coarse());
    let halved = |s: GaSettings, seed: u64| {
        let s = GaSettings {
            promoted_fraction: 0.25,
            ..s
        };
        screened_run(
            Designer::new(space.clone(), s, seed).unwrap(),
            &at_job,
            None,
            &mut None,
        )
    };
    let joint = halved(two, 5);
    for (i, r) in [(0, 0..30), (1, 30..60)] {
        let alone = halved(one, island_seed(5, i));
        assert_eq!(
            block(&joint.last, r),
            whole(&alone.last),
            "halving, island {i}"
        );
    }

    // Migration after generation 2 (interval 3), three islands of 20.
    let three = GaSettings {
        islands: 3,
        migration_interval: 3,
        ..two
    };
    let (full, states) = run_with_states(&space, three, 5);
    let before = &states[2];
    let mut pop = before.population.clone();
    let mut fit = before.fitnesses.clone();
    let ranges = [0..20, 20..40, 40..60];
    let best_of = |r: &std::ops::Range<usize>| {
        let f = &before.fitnesses;
        r.clone()
            .reduce(|a, b| if f[b] > f[a] { b } else { a })
            .unwrap()
    };
    let migrants: Vec<usize> = ranges.iter().map(best_of).collect();
    let moved: Vec<_> = migrants.iter().map(|&b| (pop[b].clone(), fit[b])).collect();
    for (i, (c, f)) in moved.into_iter().enumerate() {
        let to = ranges[(i + 1) % 3].clone();
        let worst = to
            .reduce(|a, b| if fit[b] <= fit[a] { b } else { a })
            .unwrap();
        pop[worst] = c;
        fit[worst] = f;
    }
    let settings_of_island = GaSettings {
        population: Some(20),
        ..three
    };
    let expected: Vec<ftw_designer::Chromosome> = ranges
        .iter()
        .enumerate()
        .flat_map(|(i, r)| {
            ftw_designer::next_generation(
                &space,
                &pop[r.clone()],
                &fit[r.clone()],
                &settings_of_island,
                island_seed(5, i),
                2,
            )
        })
        .collect();
    assert_eq!(states[3].population, expected, "generation 3");
    let unmigrated: Vec<ftw_designer::Chromosome> = ranges
        .iter()
        .enumerate()
        .flat_map(|(i, r)| {
            ftw_designer::next_generation(
                &space,
                &before.population[r.clone()],
                &before.fitnesses[r.clone()],
                &settings_of_island,
                island_seed(5, i),
                2,
            )
        })
        .collect();
    assert_ne!(
        states[3].population, unmigrated,
        "the migration changed nothing"
    );
    // Generation 2 was bred without migration.
    assert_eq!(
        states[2].population,
        ftw_designer::islands::next_islands(
            &space,
            (&states[1].population, &states[1].fitnesses),
            &three,
            5,
            1,
            (&ftw_designer::UniformSeeder, None),
        )
        .0
    );
    // Each island's best of generation 2 is an elite of the next island
    // there, where it beats that island's own best.
    for (i, &b) in migrants.iter().enumerate() {
        let to = &ranges[(i + 1) % 3];
        if before.fitnesses[b] > before.fitnesses[best_of(to)] {
            assert_eq!(states[3].population[to.start], before.population[b]);
        }
    }

    // Resumed after generation 2, just before the migration.
    let resumed = Designer::new(space.clone(), three, 5)
        .unwrap()
        .resume(states[2].clone())
        .unwrap()
        .search(&RayonEvaluator::new(space.clone(), coarse()), |_| {
            ControlFlow::Continue(())
        });
    assert_eq!(bits(&resumed), bits(&full), "resumed");
}

/// Island restarts (`ga.island_restart_interval = r`): after every r-th
/// generation the weakest island (the lowest best, the latest on ties;
/// never the one restarted last) is a fresh population from its own stream,
/// the other islands breed as without it, and the island restarted last
/// gets no migrant until another one restarts. With the setting off nothing
/// changes and nothing is written.
#[test]
fn the_weakest_island_restarts_from_a_fresh_population() {
    use ftw_designer::islands::{
        breed_island, island_ranges, migrant_from, restarted_island, weakest_island,
    };
    use ftw_designer::IslandRestart;
    let space = lengths_job();
    let off = GaSettings {
        population: Some(60),
        islands: 3,
        migration_interval: 2,
        rerank: 0,
        refine_max_evaluations: 0,
        ..small(13)
    };
    let on = GaSettings {
        island_restart_interval: 4,
        ..off
    };
    let states = |settings: GaSettings| {
        let mut states: Vec<GenerationState> = Vec::new();
        let designer = Designer::new(space.clone(), settings, 5).unwrap();
        let r = designer.run(
            &RayonEvaluator::new(space.clone(), coarse()),
            &mut |s: &GenerationState| {
                states.push(s.clone());
                ControlFlow::Continue(())
            },
        );
        (r, states)
    };
    let (plain, without) = states(off);
    let (r, with) = states(on);
    assert!(plain.last.island_restarts.is_empty());
    assert!(!serde_json::to_string(&plain.last)
        .unwrap()
        .contains("island_restarts"));
    // Up to the first restart the runs are one.
    for g in 0..4 {
        assert_eq!(with[g], without[g], "generation {g}");
    }
    let ranges = island_ranges(60, 3);
    let restarts = r.last.island_restarts.clone();
    assert_eq!(
        restarts.iter().map(|x| x.generation).collect::<Vec<_>>(),
        vec![4, 8, 12]
    );
    let mut last: Option<IslandRestart> = None;
    let mut checked = 0;
    for x in &restarts {
        let g = x.generation as usize;
        let before = &with[g - 1];
        let spared = last.map(|l| l.island);
        assert_ne!(
            Some(x.island),
            spared,
            "restart {x:?} hit the island restarted last"
        );
        assert_eq!(
            x.island,
            weakest_island(&ranges, &before.fitnesses, spared),
            "restart {x:?}"
        );
        // The weakest: no other candidate island has a lower best.
        let best = |i: usize| {
            before.fitnesses[ranges[i].clone()]
                .iter()
                .copied()
                .fold(f64::MIN, f64::max)
        };
        for i in (0..3).filter(|&i| Some(i) != spared) {
            assert!(
                best(i) >= best(x.island),
                "restart {x:?}: island {i} is weaker"
            );
        }
        let range = ranges[x.island].clone();
        assert_eq!(
            with[g].population[range.clone()],
            restarted_island(
                &space,
                &on,
                5,
                x.generation,
                range.len(),
                &ftw_designer::UniformSeeder
            )[..],
            "restart {x:?}: not the island's fresh population"
        );
        // The others bred from their own island and, after generation 3, 7
        // or 11 (a migration), their migrant: the island restarted before
        // gets one again once another has restarted.
        for (i, r) in ranges.iter().enumerate().filter(|&(i, _)| i != x.island) {
            let from = ranges[(i + 2) % 3].clone();
            let migrant = Some(migrant_from(
                &before.population[from.clone()],
                &before.fitnesses[from],
            ));
            assert_eq!(
                with[g].population[r.clone()],
                breed_island(
                    &space,
                    &on,
                    5,
                    i,
                    (&before.population[r.clone()], &before.fitnesses[r.clone()]),
                    migrant,
                    g as u64 - 1,
                )[..],
                "restart {x:?}: island {i}"
            );
        }
        // Two generations later (a migration), the fresh island still gets
        // no migrant.
        if let (Some(a), Some(b)) = (with.get(g + 1), with.get(g + 2)) {
            let own = (&a.population[range.clone()], &a.fitnesses[range.clone()]);
            assert_eq!(
                b.population[range.clone()],
                breed_island(&space, &on, 5, x.island, own, None, g as u64 + 1)[..],
                "restart {x:?}: the fresh island got a migrant"
            );
            checked += 1;
        }
        last = Some(*x);
    }
    assert_eq!(checked, 2, "fresh islands checked for migrants");
    // Resumed at a restart and just after one: the uninterrupted run.
    for at in [4, 5, 9] {
        let resumed = Designer::new(space.clone(), on, 5)
            .unwrap()
            .resume(with[at].clone())
            .unwrap()
            .run(
                &RayonEvaluator::new(space.clone(), coarse()),
                &mut |_: &GenerationState| ControlFlow::Continue(()),
            );
        assert_eq!(bits(&resumed), bits(&r), "resumed at {at}");
        assert_eq!(resumed.last, r.last, "resumed at {at}");
    }
    // One island restarts nothing: refused, naming the field.
    let one = GaSettings { islands: 1, ..on };
    let e = match Designer::new(space.clone(), one, 5) {
        Ok(_) => panic!("one island with island restarts was accepted"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("ga.island_restart_interval"), "{e}");
}

/// Every chromosome of `state` has the fitness `evaluator` gives it, bit
/// for bit.
fn assert_scored_by(state: &GenerationState, evaluator: &RayonEvaluator) {
    for (i, c) in state.population.iter().enumerate() {
        assert_eq!(
            state.fitnesses[i].to_bits(),
            ftw_designer::fitness_of(&evaluator.evaluate_one(c)).to_bits(),
            "generation {} chromosome {i}",
            state.generation
        );
    }
}

/// Moved orientations (issue 39, `ga.shift_orientations`): on a pose task
/// every chromosome of generation `t` has the fitness a separate evaluator
/// gives it with `shifted_settings(t)`, whose orientation seed is the
/// search's on the first lattice and one of its own on each later one; the
/// run is the shifted grid's alone on the first lattice and differs after
/// it, and its result is measured with the search's own settings.
#[test]
fn moved_orientations_score_every_lattice_on_orientations_of_its_own() {
    use ftw_designer::{fitness_of, shifted_settings};
    let space = GeneSpace::new(4, TaskKind::PlanarPose)
        .unwrap()
        .with_total_length(4.0)
        .unwrap();
    let search = EstimatorSettings {
        grid: 0.25,
        orientations: 4,
        orientation_seed: 0,
        grid_shift: [0.0, 0.0],
    };
    let settings = GaSettings {
        shift_grid: true,
        shift_interval: 2,
        shift_orientations: true,
        rerank: 0,
        ..small(6)
    };
    let run = |ga: GaSettings| {
        let mut states = Vec::new();
        let r = Designer::new(space.clone(), ga, 5).unwrap().search(
            &RayonEvaluator::new(space.clone(), search),
            |s| {
                states.push(s.clone());
                ControlFlow::Continue(())
            },
        );
        (r, states)
    };
    let (full, states) = run(settings);
    assert_eq!(states.len(), 6);
    assert!(full.best.fitness > 0.0, "a pose workspace to compare");
    for s in &states {
        let at = shifted_settings(search, s.generation, &settings);
        assert_eq!(
            at.orientation_seed == search.orientation_seed,
            s.generation < 2,
            "generation {}",
            s.generation
        );
        assert_scored_by(s, &RayonEvaluator::new(space.clone(), at));
    }
    let grid_only = run(GaSettings {
        shift_orientations: false,
        ..settings
    })
    .1;
    assert_eq!(states[..2], grid_only[..2], "the first lattice");
    assert_ne!(states[5].fitnesses, grid_only[5].fitnesses);
    let own = RayonEvaluator::new(space.clone(), search);
    assert_eq!(
        full.best.fitness.to_bits(),
        fitness_of(&own.evaluate_one(&full.best.chromosome)).to_bits()
    );
}

/// The shifted search grid (issue 17, `ga.shift_grid`): every chromosome of
/// generation `t` has the fitness a separate evaluator gives it on the
/// grid moved by `generation_shift(t, 2)` (two generations per lattice;
/// generation 0 on the cell centres, as without the setting); the run's best is each generation's champion
/// and the stall count follows the champion's identity; the result is
/// measured on the cell centres; with successive halving the elites are
/// scored again on every lattice, and a resumed run equals the
/// uninterrupted one.
#[test]
fn a_shifted_grid_scores_every_generation_on_its_own_lattice() {
    use ftw_designer::{fitness_of, generation_shift, shifted_settings};
    let space = lengths_job();
    let settings = GaSettings {
        shift_grid: true,
        shift_interval: 2,
        rerank: 0,
        ..small(6)
    };
    let on = |t: u64| RayonEvaluator::new(space.clone(), shifted_settings(coarse(), t, &settings));
    let (full, states) = run_with_states(&space, settings, 5);
    assert_eq!(states.len(), 6);
    assert_eq!(generation_shift(1, 2), [0.0, 0.0]);
    assert_eq!(generation_shift(2, 2), [-0.5, -0.5]);
    let mut previous: Option<&GenerationState> = None;
    for s in &states {
        assert_scored_by(s, &on(s.generation));
        let top = (0..s.fitnesses.len())
            .reduce(|a, b| {
                if s.fitnesses[b] > s.fitnesses[a] {
                    b
                } else {
                    a
                }
            })
            .unwrap();
        assert_eq!(s.best.chromosome, s.population[top], "{}", s.generation);
        let stall = match previous {
            Some(p) if p.best.chromosome == s.best.chromosome => p.stall + 1,
            _ => 0,
        };
        assert_eq!(s.stall, stall, "generation {}", s.generation);
        previous = Some(s);
    }
    let unshifted = run_with_states(
        &space,
        GaSettings {
            shift_grid: false,
            ..settings
        },
        5,
    )
    .1;
    assert_eq!(
        states[0], unshifted[0],
        "generation 0 is on the cell centres"
    );
    assert_ne!(states[5].fitnesses, unshifted[5].fitnesses);
    // The result on the centres.
    let centred = RayonEvaluator::new(space.clone(), coarse());
    assert_eq!(
        full.best.fitness.to_bits(),
        fitness_of(&centred.evaluate_one(&full.best.chromosome)).to_bits()
    );
    assert_eq!(full.best.record.map(|r| r.ratio), Some(full.best.fitness));

    // Successive halving on the shifted grid: the elites of the last
    // generation carry their fitness on its lattice; resumed after
    // generation 3, the same run.
    let halved = GaSettings {
        promoted_fraction: 0.25,
        ..settings
    };
    let at_job = RayonEvaluator::new(space.clone(), coarse());
    let mut none = None;
    let go = |d: Designer, stop_at: Option<u64>, saved: &mut Option<String>| {
        screened_run(d, &at_job, stop_at, saved)
    };
    let whole = go(
        Designer::new(space.clone(), halved, 5).unwrap(),
        None,
        &mut none,
    );
    let last = &whole.last;
    let e = on(last.generation);
    for i in 0..halved.elite_count(30) {
        assert_eq!(
            last.fitnesses[i].to_bits(),
            fitness_of(&e.evaluate_one(&last.population[i])).to_bits(),
            "elite {i}"
        );
    }
    let mut saved = None;
    go(
        Designer::new(space.clone(), halved, 5).unwrap(),
        Some(3),
        &mut saved,
    );
    let state: GenerationState = serde_json::from_str(&saved.unwrap()).unwrap();
    let resumed = go(
        Designer::new(space.clone(), halved, 5)
            .unwrap()
            .resume(state)
            .unwrap(),
        None,
        &mut none,
    );
    assert_eq!(bits(&resumed), bits(&whole), "resumed");
}

/// The design run announces its phases in order, each with the fidelity of
/// the plan it measures at: the screening generations, the search, the
/// re-ranking, the refinement, the verification; a run resumed after the
/// switch starts in the search, and a cancelled run is neither refined nor
/// verified.
#[test]
fn the_run_announces_its_phases_in_order_with_their_fidelities() {
    use ftw_designer::{Observer, Phase};
    /// The phases heard, and the generation to stop after.
    struct Phases(Vec<Phase>, Option<u64>, Option<GenerationState>);
    impl Observer for Phases {
        fn generation(&mut self, s: &GenerationState) -> ControlFlow<()> {
            self.2 = Some(s.clone());
            if Some(s.generation) == self.1 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        }
        fn phase(&mut self, phase: Phase) {
            self.0.push(phase);
        }
    }
    let space = lengths_job();
    let settings = GaSettings {
        screening_generations: 2,
        ..small(4)
    };
    let p = plan();
    let at_job = RayonEvaluator::new(space.clone(), coarse());
    let mut heard = Phases(Vec::new(), None, None);
    let full = Designer::new(space.clone(), settings, 5)
        .unwrap()
        .run(&at_job, &mut heard);
    assert_eq!(full.plan, p);
    let names: Vec<&str> = heard.0.iter().map(Phase::name).collect();
    assert_eq!(
        names,
        [
            "screening",
            "search",
            "re-ranking",
            "refinement",
            "verification"
        ]
    );
    let fidelities: Vec<EstimatorSettings> = heard.0.iter().map(Phase::fidelity).collect();
    assert_eq!(
        fidelities,
        [
            p.screening,
            p.search,
            p.verification,
            p.search,
            p.verification
        ]
    );
    // Stopped after generation 2 (the first at the job's fidelity), resumed.
    let mut stopped = Phases(Vec::new(), Some(2), None);
    let cancelled = Designer::new(space.clone(), settings, 5)
        .unwrap()
        .run(&at_job, &mut stopped);
    assert_eq!(cancelled.stop, ftw_designer::StopReason::Cancelled);
    let names: Vec<&str> = stopped.0.iter().map(Phase::name).collect();
    assert_eq!(
        names,
        ["screening", "search"],
        "no refinement, no verification"
    );
    let mut resumed = Phases(Vec::new(), None, None);
    let again = Designer::new(space.clone(), settings, 5)
        .unwrap()
        .resume(stopped.2.unwrap())
        .unwrap()
        .run(&at_job, &mut resumed);
    let names: Vec<&str> = resumed.0.iter().map(Phase::name).collect();
    assert_eq!(
        names,
        ["search", "re-ranking", "refinement", "verification"]
    );
    assert_eq!(bits(&again), bits(&full), "resumed");
}

/// Restarts (`ga.restarts`, issue 39): a stalled run begins again from a
/// new initial population instead of stopping, as often as the setting
/// allows; up to its first restart it is the run without restarts, the
/// restart's generation is `restart_islands` (not bred from the replaced
/// population), the run's best never falls, the replaced populations' best
/// designs are archived for the re-ranking, and a run resumed at or just
/// before a restart equals the uninterrupted one bit for bit.
#[test]
fn a_stalled_run_restarts_from_a_new_population_and_keeps_its_best() {
    use ftw_designer::islands::restart_islands;
    use ftw_designer::{StopReason, UniformSeeder};
    let space = limits_job();
    let settings = GaSettings {
        stall_generations: 2,
        refine_max_evaluations: 0,
        restarts: 2,
        ..small(40)
    };
    let plain = run(
        &space,
        GaSettings {
            restarts: 0,
            ..settings
        },
        9,
    );
    assert_eq!(plain.stop, StopReason::Stalled);
    let (r, states) = run_with_states(&space, settings, 9);
    let at = r.last.restarted_at.clone();
    assert_eq!(at.len(), 2, "two restarts in 40 generations: {at:?}");
    assert_eq!(
        r.stop,
        StopReason::Stalled,
        "stalled after its last restart"
    );
    // Up to the first restart, the plain run.
    assert_eq!(at[0] as usize, plain.history.len());
    assert_eq!(&r.history[..plain.history.len()], &plain.history[..]);
    // The generation of restart k is the new population of restart k.
    for (k, &g) in at.iter().enumerate() {
        let s = &states[g as usize];
        assert_eq!(s.generation, g);
        assert_eq!(
            s.population,
            restart_islands(&space, &settings, 9, k + 1, &UniformSeeder)
        );
        assert_eq!(s.stall, 0);
    }
    assert_ne!(
        states[at[0] as usize].population,
        states[at[1] as usize].population
    );
    // The run's best never falls; the archive grows at each restart only.
    for w in states.windows(2) {
        assert!(w[1].best.fitness >= w[0].best.fitness);
        let restarted = at.contains(&w[1].generation);
        assert_eq!(w[1].archive.len() > w[0].archive.len(), restarted);
        assert_eq!(w[1].archive.len(), w[1].archive_fitnesses.len());
    }
    assert!(r.best.fitness >= plain.best.fitness);
    // Resumed from the state just before a restart and from the restart's.
    for g in [at[0] - 1, at[0], at[1]] {
        let json = serde_json::to_string(&states[g as usize]).unwrap();
        let state: GenerationState = serde_json::from_str(&json).unwrap();
        let resumed = Designer::new(space.clone(), settings, 9)
            .unwrap()
            .resume(state)
            .unwrap()
            .search(&RayonEvaluator::new(space.clone(), coarse()), |_| {
                ControlFlow::Continue(())
            });
        assert_eq!(bits(&resumed), bits(&r), "resumed after generation {g}");
        assert_eq!(resumed.last, r.last);
    }
    // A job without restarts writes none of the new fields.
    let json = serde_json::to_string(&plain.last).unwrap();
    assert!(
        !json.contains("restarted_at") && !json.contains("archive"),
        "{json}"
    );
}

/// A restart comes only after the switch from the screening fidelity: a
/// best scored at the screening fidelity is not compared with a restart's
/// population at the job's (the switch scores the population again and
/// starts the stall count anew), and every restart is a generation at the
/// job's fidelity with a restart left.
#[test]
fn restarts_wait_for_the_switch_from_the_screening_fidelity() {
    let space = limits_job();
    let settings = GaSettings {
        stall_generations: 1,
        screening_generations: 3,
        refine_max_evaluations: 0,
        rerank: 2,
        restarts: 4,
        ..small(30)
    };
    let mut states: Vec<GenerationState> = Vec::new();
    let r = Designer::new(space.clone(), settings, 3).unwrap().run(
        &RayonEvaluator::new(space.clone(), coarse()),
        &mut |s: &GenerationState| {
            states.push(s.clone());
            ControlFlow::Continue(())
        },
    );
    let at = &r.last.restarted_at;
    assert!(!at.is_empty(), "no restart in 30 generations of stall 1");
    assert!(at.len() <= 4);
    // The restart of generation g follows generation g - 1 >= 3, the first
    // at the job's fidelity.
    assert!(at.iter().all(|&g| g > 3), "{at:?}");
    // The stall before the switch (generation 2, stalled here) ends no run
    // and starts no restart: generation 3 is bred, not restarted.
    assert!(
        states[2].stall >= 1,
        "the case this test is for: {}",
        states[2].stall
    );
    assert_eq!(states[3].generation, 3);
    assert!(!at.contains(&3));
}

/// An evaluator whose batches may run side by side and finish in an order
/// of their own (each sleeps 0 to 3 ms, by its content), so that islands
/// that advance on their own finish out of order; it notes whether a batch
/// was ever scored more than one generation past the last whole
/// generation the observer saw (an island ahead) and how many batches ran
/// at once.
struct Overlapping {
    inner: RayonEvaluator,
    seen: std::sync::atomic::AtomicU64,
    ahead: std::sync::atomic::AtomicBool,
    running: std::sync::atomic::AtomicUsize,
    most_at_once: std::sync::atomic::AtomicUsize,
}

impl Overlapping {
    fn new(space: &GeneSpace) -> Overlapping {
        Overlapping {
            inner: RayonEvaluator::new(space.clone(), coarse()),
            seen: 0.into(),
            ahead: false.into(),
            running: 0.into(),
            most_at_once: 0.into(),
        }
    }

    /// The observer of a run, noting each whole generation it sees.
    fn saw(&self, s: &GenerationState) {
        self.seen
            .store(s.generation, std::sync::atomic::Ordering::SeqCst);
    }
}

impl ftw_designer::Evaluator for Overlapping {
    fn settings(&self) -> EstimatorSettings {
        self.inner.settings()
    }

    fn evaluate_at(
        &self,
        settings: &EstimatorSettings,
        batch: &[ftw_designer::Chromosome],
    ) -> Vec<ftw_designer::Evaluation> {
        use std::sync::atomic::Ordering::SeqCst;
        let now = self.running.fetch_add(1, SeqCst) + 1;
        self.most_at_once.fetch_max(now, SeqCst);
        let h = batch
            .iter()
            .flat_map(|c| c.genes.iter())
            .fold(0u64, |h, g| h.rotate_left(7) ^ g.to_bits());
        std::thread::sleep(std::time::Duration::from_micros(h % 3000));
        let out = self.inner.evaluate_at(settings, batch);
        self.running.fetch_sub(1, SeqCst);
        out
    }

    fn evaluate_in(
        &self,
        generation: u64,
        settings: &EstimatorSettings,
        batch: &[ftw_designer::Chromosome],
    ) -> Vec<ftw_designer::Evaluation> {
        use std::sync::atomic::Ordering::SeqCst;
        if generation > self.seen.load(SeqCst) + 1 {
            self.ahead.store(true, SeqCst);
        }
        self.evaluate_at(settings, batch)
    }

    fn concurrent(&self) -> Option<&(dyn ftw_designer::Evaluator + Sync)> {
        Some(self)
    }
}

/// Islands that advance on their own (issue 39): with an evaluator whose
/// batches overlap, each island breeds and scores its next generation
/// without waiting for the others (one generation ahead at most), and the
/// run is the one-batch run bit for bit: every generation the observer
/// sees, the result, its evaluation count, with migration, successive
/// halving, a screening schedule, restarts, a shifted grid, a cancel and a
/// resume.
#[test]
fn islands_that_advance_on_their_own_are_the_one_batch_run_bit_for_bit() {
    use ftw_designer::StopReason;
    let space = lengths_job();
    let base = GaSettings {
        population: Some(60),
        islands: 3,
        migration_interval: 3,
        rerank: 3,
        refine_max_evaluations: 20,
        ..small(14)
    };
    let jobs = [
        ("migration", base),
        (
            "halving, screening, restarts",
            GaSettings {
                promoted_fraction: 0.25,
                screening_generations: 2,
                stall_generations: 2,
                restarts: 2,
                ..base
            },
        ),
        (
            "halving on a shifted grid",
            GaSettings {
                promoted_fraction: 0.5,
                shift_grid: true,
                shift_interval: 1,
                ..base
            },
        ),
        (
            "island restarts, halving, a shifted grid",
            GaSettings {
                island_restart_interval: 4,
                migration_interval: 2,
                promoted_fraction: 0.5,
                shift_grid: true,
                shift_interval: 3,
                ..base
            },
        ),
    ];
    for (name, settings) in jobs {
        let designer = || Designer::new(space.clone(), settings, 3).unwrap();
        let mut one_batch = Vec::new();
        let plain = designer().run(
            &RayonEvaluator::new(space.clone(), coarse()),
            &mut |s: &GenerationState| {
                one_batch.push(serde_json::to_string(s).unwrap());
                ControlFlow::Continue(())
            },
        );
        let overlapping = Overlapping::new(&space);
        let mut own = Vec::new();
        let r = designer().run(&overlapping, &mut |s: &GenerationState| {
            overlapping.saw(s);
            own.push(serde_json::to_string(s).unwrap());
            ControlFlow::Continue(())
        });
        assert_eq!(own.len(), one_batch.len(), "{name}: generations seen");
        if let Some(g) = (0..own.len()).find(|&g| own[g] != one_batch[g]) {
            panic!("{name}: generation {g} is not the one-batch run's");
        }
        assert_eq!(bits(&r), bits(&plain), "{name}: the result");
        assert_eq!(r.last, plain.last, "{name}");
        assert_eq!(r.evaluations, plain.evaluations, "{name}: evaluations");
        assert_eq!(r.reranking, plain.reranking, "{name}");
        assert_eq!(r.stop, plain.stop, "{name}");
        use std::sync::atomic::Ordering::SeqCst;
        assert!(
            overlapping.ahead.load(SeqCst),
            "{name}: no island ran ahead"
        );
        assert!(
            overlapping.most_at_once.load(SeqCst) > 1,
            "{name}: no two batches at once"
        );
        if name.contains("halving, screening, restarts") {
            assert!(!r.last.restarted_at.is_empty(), "{name}: no restart ran");
        }
        if name.contains("island restarts") {
            assert_eq!(r.last.island_restarts.len(), 3, "{name}: island restarts");
        }

        // Cancelled after generation 5, and resumed from it.
        let overlapping = Overlapping::new(&space);
        let mut saved = None;
        let cancelled = designer().run(&overlapping, &mut |s: &GenerationState| {
            overlapping.saw(s);
            if s.generation == 5 {
                saved = Some(s.clone());
                return ControlFlow::Break(());
            }
            ControlFlow::Continue(())
        });
        assert_eq!(cancelled.stop, StopReason::Cancelled, "{name}");
        assert_eq!(cancelled.last.generation, 5, "{name}");
        assert_eq!(
            serde_json::to_string(&cancelled.last).unwrap(),
            one_batch[5],
            "{name}: the cancelled run's last generation"
        );
        let resumed = designer()
            .resume(saved.expect("generation 5 seen"))
            .unwrap()
            .run(&Overlapping::new(&space), &mut |_: &GenerationState| {
                ControlFlow::Continue(())
            });
        assert_eq!(bits(&resumed), bits(&plain), "{name}: resumed");
    }
}

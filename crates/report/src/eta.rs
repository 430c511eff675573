//! The time left of a whole design job, as a range: what `ftw design`,
//! `ftw watch`, the dashboard and the Python package show (one model, so
//! they agree).
//!
//! The key decision: the search's end is not known in advance (it stops at
//! the generation cap, or earlier once the best has not improved for
//! `stall_generations`), so the time left is given as the range between its
//! two ends, the first at the fastest pace of the last generations and the
//! second at their mean pace, plus the phases after
//! the search (re-ranking, refinement, verification) at their cost in
//! search evaluations ([`crate::phase_note`]) at the measured time per
//! evaluation. A phase already running counts from when it started.
//!
//! `seconds left = pace x generations left + seconds per evaluation x
//! (rerank x C + refinement + 1 + 2 C)`, with `C` =
//! [`ftw_designer::VERIFICATION_COST`] and the refinement between its
//! fewest rounds (`2 x free genes` per halving of the step until
//! `refine_min_step`) and `refine_max_evaluations` (with `ga.polish`, plus
//! its first simplices, at least, and its budget and checks, at most).

use ftw_designer::{GaSettings, GenerationState, Phase, Polish, VERIFICATION_COST};
use std::collections::VecDeque;
use std::time::Instant;

/// The time left of a job: between `at_least` and `at_most` seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eta {
    /// If the search stalls as soon as it can and the phases after it take
    /// their fewest evaluations.
    pub at_least: f64,
    /// If the search runs to its generation cap and refinement takes all its
    /// evaluations.
    pub at_most: f64,
}

impl Eta {
    /// `12 s to 3 min 05 s`, or one figure when both ends round alike.
    pub fn text(&self) -> String {
        let (lo, hi) = (duration(self.at_least), duration(self.at_most));
        if lo == hi {
            lo
        } else {
            format!("{lo} to {hi}")
        }
    }

    /// The same range `seconds` later (never under zero).
    pub fn later(&self, seconds: f64) -> Eta {
        Eta {
            at_least: (self.at_least - seconds).max(0.0),
            at_most: (self.at_most - seconds).max(0.0),
        }
    }
}

/// `s` seconds as `1 h 02 min`, `3 min 05 s` or `12 s`.
pub fn duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..=59 => format!("{s} s"),
        60..=3599 => format!("{} min {:02} s", s / 60, s % 60),
        _ => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}

/// How many of the last generations set the pace.
const PACE_WINDOW: usize = 5;

/// The phases after the search in their order: re-ranking, refinement,
/// verification, each with its cost in search evaluations (fewest, most).
fn after_search(ga: &GaSettings, free_genes: usize) -> [(f64, f64); 3] {
    let rerank = ga.rerank as f64 * VERIFICATION_COST;
    let poll = (2 * free_genes).max(1);
    let most_refine = (ga.refine_max_evaluations / poll * poll) as f64;
    let halvings = if ga.refine_min_step > 0.0 && ga.refine_initial_step >= ga.refine_min_step {
        (ga.refine_initial_step / ga.refine_min_step).log2().floor() as usize + 1
    } else {
        1
    };
    let least_refine = ((halvings * poll) as f64).min(most_refine);
    // The polish (`ga.polish`) counts with the refinement, its phase: at
    // least every start's first simplex, at most its budget and the
    // verification of every start.
    let (least_polish, most_polish) = if ga.polish == Polish::Off {
        (0.0, 0.0)
    } else {
        let starts = ga.polish_starts as f64;
        (
            (starts * free_genes as f64).min(ga.polish_max_evaluations as f64),
            ga.polish_max_evaluations as f64 + starts * VERIFICATION_COST,
        )
    };
    let (least_refine, most_refine) = (least_refine + least_polish, most_refine + most_polish);
    let verify = 1.0 + 2.0 * VERIFICATION_COST;
    [
        (rerank, rerank),
        (least_refine, most_refine),
        (verify, verify),
    ]
}

/// The place of a phase after the search in [`after_search`]'s order.
fn order(phase: &Phase) -> Option<usize> {
    match phase {
        Phase::Screening { .. } | Phase::Search { .. } => None,
        Phase::Reranking { .. } => Some(0),
        Phase::Refinement { .. } => Some(1),
        Phase::Verification { .. } => Some(2),
    }
}

/// Follows one run of a design job (a process's: a resumed job starts
/// afresh) and gives its [`Eta`].
#[derive(Debug, Clone)]
pub struct JobClock {
    ga: GaSettings,
    free_genes: usize,
    /// (when, generations finished) at each of the last generations, the
    /// run's start first.
    marks: VecDeque<(Instant, u64)>,
    /// Generations since the best improved, at the last generation.
    stall: u64,
    /// Restarts done (`ga.restarts`), at the last generation.
    restarts: u64,
    /// The phase after the search that runs, and since when.
    phase: Option<(Phase, Instant)>,
    /// Seconds per search evaluation over the search so far.
    per_evaluation: Option<f64>,
}

impl JobClock {
    /// A clock for a run of a job with GA settings `ga` and `free_genes`
    /// genes, started at `now` with `generations_done` generations already
    /// finished (a resumed run).
    pub fn new(
        ga: &GaSettings,
        free_genes: usize,
        generations_done: u64,
        now: Instant,
    ) -> JobClock {
        JobClock {
            ga: *ga,
            free_genes,
            marks: VecDeque::from([(now, generations_done)]),
            stall: 0,
            restarts: 0,
            phase: None,
            per_evaluation: None,
        }
    }

    /// A generation finished at `now`; `evaluations` is the count of
    /// evaluations made so far (cache hits not counted) and
    /// `evaluation_seconds` the wall time spent waiting for them, both since
    /// the run started.
    ///
    /// The time per evaluation is `evaluation_seconds / evaluations`, not
    /// the generations' pace over their evaluations: as a population
    /// converges, more of its chromosomes are cached and a generation's time
    /// is more and more the GA's own, which would inflate the phases after
    /// the search (found by tests/eta/measure.py on e2e.toml: 47 s shown for
    /// 22 s left).
    pub fn generation(
        &mut self,
        state: &GenerationState,
        evaluations: u64,
        evaluation_seconds: f64,
        now: Instant,
    ) {
        self.stall = state.stall as u64;
        self.restarts = state.restarted_at.len() as u64;
        self.marks.push_back((now, state.generation + 1));
        // The first generation of a run carries its seeding and start-up:
        // once there are enough, the pace is of the later ones only.
        while self.marks.len() > PACE_WINDOW + 1 {
            self.marks.pop_front();
        }
        if evaluations > 0 {
            self.per_evaluation = Some(evaluation_seconds / evaluations as f64);
        }
    }

    /// A phase started at `now`.
    pub fn phase(&mut self, phase: Phase, now: Instant) {
        self.phase = match phase {
            Phase::Screening { .. } | Phase::Search { .. } => None,
            p => Some((p, now)),
        };
    }

    /// The time left at `now`; `None` before the run's first generation (no
    /// pace yet).
    pub fn eta(&self, now: Instant) -> Option<Eta> {
        let per_evaluation = self.per_evaluation?;
        let (&(t0, g0), &(t1, g1)) = (self.marks.front()?, self.marks.back()?);
        let max = self.ga.max_generations as u64;
        let since_last = now.duration_since(t1).as_secs_f64();
        let phases = after_search(&self.ga, self.free_genes);
        if let Some((k, since)) = self.phase.as_ref().and_then(|(p, t)| Some((order(p)?, t))) {
            // The running phase counts down from its own cost; the later
            // ones are whole.
            let spent = now.duration_since(*since).as_secs_f64();
            let (plo, phi) = phases[k];
            let rest = |pick: fn(&(f64, f64)) -> f64| -> f64 {
                phases[k + 1..].iter().map(pick).sum::<f64>() * per_evaluation
            };
            let lo = rest(|c| c.0) + (plo * per_evaluation - spent).max(0.0);
            let hi = rest(|c| c.1) + (phi * per_evaluation - spent).max(0.0);
            return Some(Eta {
                at_least: lo,
                at_most: hi.max(lo),
            });
        }
        if g1 <= g0 {
            return None;
        }
        let pace = t1.duration_since(t0).as_secs_f64() / (g1 - g0) as f64;
        // A search's generations get faster as its population converges
        // into the cache, so the fewest seconds count at the fastest pace
        // of the window, the most at its mean.
        let fastest = self
            .marks
            .iter()
            .zip(self.marks.iter().skip(1))
            .filter(|(a, b)| b.1 > a.1)
            .map(|(a, b)| b.0.duration_since(a.0).as_secs_f64() / (b.1 - a.1) as f64)
            .fold(pace, f64::min);
        let left_most = max.saturating_sub(g1);
        // Each restart left (`ga.restarts`) is one more generation and a
        // whole stall after it.
        let stall_generations = self.ga.stall_generations as u64;
        let restarts_left = (self.ga.restarts as u64).saturating_sub(self.restarts);
        let stall_left =
            stall_generations.saturating_sub(self.stall) + restarts_left * (1 + stall_generations);
        let screening = self.ga.screening_generations as u64;
        let left_least = stall_left.max(screening.saturating_sub(g1)).min(left_most);
        let after_lo: f64 = phases.iter().map(|c| c.0).sum();
        let after_hi: f64 = phases.iter().map(|c| c.1).sum();
        let search = |left: u64, pace: f64| (left as f64 * pace - since_last).max(0.0);
        Some(Eta {
            at_least: search(left_least, fastest) + after_lo * per_evaluation,
            at_most: search(left_most, pace) + after_hi * per_evaluation,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_designer::{Chromosome, GenerationStats, Scored};
    use std::time::Duration;

    fn ga() -> GaSettings {
        GaSettings {
            max_generations: 20,
            stall_generations: 5,
            rerank: 2,
            refine_max_evaluations: 40,
            refine_initial_step: 0.1,
            refine_min_step: 0.025,
            screening_generations: 0,
            ..GaSettings::default()
        }
    }

    fn state(generation: u64, stall: usize) -> GenerationState {
        let c = Chromosome::new(vec![0.0]);
        GenerationState {
            generation,
            population: vec![c.clone()],
            fitnesses: vec![0.0],
            best: Scored {
                chromosome: c,
                fitness: 0.0,
                record: None,
            },
            stall,
            history: vec![GenerationStats {
                generation,
                best: 0.0,
                mean: 0.0,
            }],
            restarted_at: Vec::new(),
            archive: Vec::new(),
            archive_fitnesses: Vec::new(),
            island_restarts: Vec::new(),
        }
    }

    /// Generations of 2 s with 10 evaluations each (0.2 s an evaluation);
    /// 2 free genes (polls of 4): refinement 12 to 40 evaluations
    /// (halvings 0.1, 0.05, 0.025: 3 rounds), re-ranking 2 x 4 = 8,
    /// verification 9.
    #[test]
    fn the_range_runs_from_the_stall_to_the_cap_plus_the_phases_after() {
        let t = Instant::now();
        let mut clock = JobClock::new(&ga(), 2, 0, t);
        assert!(clock.eta(t).is_none(), "no pace yet");
        for g in 0..4 {
            let now = t + Duration::from_secs(2 * (g + 1));
            clock.generation(&state(g, 1), 10 * (g + 1), 2.0 * (g + 1) as f64, now);
        }
        let now = t + Duration::from_secs(8);
        let eta = clock.eta(now).unwrap();
        // 16 generations left at most, 4 at least (stall 1 of 5).
        let after = |refine: f64| (8.0 + refine + 9.0) * 0.2;
        assert!(
            (eta.at_most - (16.0 * 2.0 + after(40.0))).abs() < 1e-9,
            "{eta:?}"
        );
        assert!(
            (eta.at_least - (4.0 * 2.0 + after(12.0))).abs() < 1e-9,
            "{eta:?}"
        );
        // A second later, a second less.
        let later = clock.eta(now + Duration::from_secs(1)).unwrap();
        assert!((eta.at_most - later.at_most - 1.0).abs() < 1e-9);
    }

    /// With restarts left (`ga.restarts`), the search cannot stop before
    /// each has run a generation and a whole stall; a restart done counts
    /// no more.
    #[test]
    fn each_restart_left_adds_a_generation_and_a_stall_to_the_least() {
        let t = Instant::now();
        let ga = GaSettings {
            max_generations: 40,
            restarts: 2,
            ..ga()
        };
        let at_least = |restarted_at: Vec<u64>| {
            let mut clock = JobClock::new(&ga, 2, 0, t);
            for g in 0..4 {
                let now = t + Duration::from_secs(2 * (g + 1));
                let s = GenerationState {
                    restarted_at: restarted_at.clone(),
                    ..state(g, 1)
                };
                clock.generation(&s, 10 * (g + 1), 2.0 * (g + 1) as f64, now);
            }
            clock.eta(t + Duration::from_secs(8)).unwrap().at_least
        };
        let after = (8.0 + 12.0 + 9.0) * 0.2;
        // Stall 1 of 5, then 2 x (1 + 5): 16 generations of 2 s.
        assert!((at_least(vec![]) - (16.0 * 2.0 + after)).abs() < 1e-9);
        // One restart done: 4 + 6.
        assert!((at_least(vec![2]) - (10.0 * 2.0 + after)).abs() < 1e-9);
    }

    #[test]
    fn the_phases_after_the_search_count_down_and_none_is_left_out() {
        let t = Instant::now();
        let mut clock = JobClock::new(&ga(), 2, 0, t);
        for g in 0..20 {
            clock.generation(
                &state(g, 0),
                10 * (g + 1),
                2.0 * (g + 1) as f64,
                t + Duration::from_secs(2 * (g + 1)),
            );
        }
        let fidelity =
            ftw_workspace::EstimatorSettings::for_task(ftw_kinematics::TaskKind::PlanarPosition);
        let start = t + Duration::from_secs(40);
        clock.phase(
            Phase::Reranking {
                candidates: 2,
                fidelity,
            },
            start,
        );
        let eta = clock.eta(start).unwrap();
        assert!(
            (eta.at_most - (8.0 + 40.0 + 9.0) * 0.2).abs() < 1e-9,
            "{eta:?}"
        );
        assert!(eta.at_least > 0.0, "re-ranking still ahead: {eta:?}");
        clock.phase(
            Phase::Verification { fidelity },
            start + Duration::from_secs(5),
        );
        let eta = clock.eta(start + Duration::from_secs(5)).unwrap();
        assert!((eta.at_most - 9.0 * 0.2).abs() < 1e-9, "{eta:?}");
        let eta = clock.eta(start + Duration::from_secs(60)).unwrap();
        assert_eq!(eta.at_most, 0.0, "past its estimate: zero, not negative");
    }

    #[test]
    fn texts() {
        assert_eq!(duration(185.0), "3 min 05 s");
        let eta = Eta {
            at_least: 12.0,
            at_most: 185.0,
        };
        assert_eq!(eta.text(), "12 s to 3 min 05 s");
        let same = Eta {
            at_least: 12.2,
            at_most: 11.9,
        };
        assert_eq!(same.text(), "12 s");
    }
}

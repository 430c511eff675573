//! The polish (`ga.polish = "nelder-mead"`, off by default): a local
//! search over all free genes at once, after the coordinate-ascent
//! refinement, from the best few re-ranked designs.
//!
//! Coordinate ascent moves one gene at a time, so it stops on a ridge that
//! runs across the gene axes (case 1: the limits of joints 2 and 3 and the
//! lengths move together at the optimum); which ridge the GA leaves it on
//! depends on the seed. A Nelder-Mead simplex moves every gene at once and
//! follows such a ridge.
//!
//! How it runs: one simplex per start, all in lockstep: each step asks every
//! unfinished simplex for its next points (the `n` vertices of its initial
//! simplex, a reflection, an expansion, a contraction, or the `n` points of
//! a shrink) and evaluates them as one batch through the [`Evaluator`] at
//! the search fidelity (the cache's). No random numbers, no dependence on
//! the order evaluations finish: the same starts give the same result bit
//! for bit. Every point is repaired ([`GeneSpace::repair`]) before it is a
//! vertex. A simplex whose vertices are all within `polish_min_step` of its
//! best (as a fraction of each gene's range) restarts around its best with
//! half the step, the other way round, until the step is below
//! `polish_min_step`. Each start has `polish_max_evaluations / starts`
//! candidates (cache hits included); a simplex whose next points would
//! exceed them ends. A simplex always holds its start, so its best is never
//! worse than the start at the search fidelity.
//!
//! The caller ([`crate::Designer::run`]) verifies the results at the
//! verification fidelity and keeps the best of them only if it is better
//! there than the design before the polish.

use crate::chromosome::Chromosome;
use crate::evaluator::{fitness_of, Evaluation, Evaluator, FitnessCache};
use crate::genes::GeneSpace;
use crate::settings::GaSettings;
use serde::{Deserialize, Serialize};

/// A polished design and what it cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Polished {
    /// The best chromosome of the simplex (the start if nothing beat it).
    pub chromosome: Chromosome,
    /// Its fitness at the search fidelity.
    pub fitness: f64,
    /// Its evaluation (`None` when no point beat the start).
    pub evaluation: Option<Evaluation>,
    /// Candidates looked up for this start (cache hits included).
    pub candidates: usize,
}

/// What the polish did, for result.json (in [`crate::Reranking::polish`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Polishing {
    /// The starts' fitnesses at the verification fidelity (the first is the
    /// design after refinement).
    pub start_verified_fitness: Vec<f64>,
    /// The polished designs' fitnesses at the search fidelity, per start.
    pub search_fitness: Vec<f64>,
    /// The polished designs' fitnesses at the verification fidelity, per start.
    pub verified_fitness: Vec<f64>,
    /// The start whose polished design is the best verified.
    pub chosen: usize,
    /// Whether it was kept (else the design after refinement is the result).
    pub kept: bool,
    /// Candidates looked up, all starts together (cache hits included).
    pub candidates: usize,
}

// Nelder-Mead coefficients (the standard ones).
const REFLECT: f64 = 1.0;
const EXPAND: f64 = 2.0;
const CONTRACT: f64 = 0.5;
const SHRINK: f64 = 0.5;

/// What a simplex waits for.
#[derive(Debug, Clone)]
enum Stage {
    /// The vertices of a new simplex around `vertices[0]`.
    Init,
    /// A reflection of the worst vertex.
    Reflect,
    /// An expansion, after the reflection `(x, f)` beat the best.
    Expand(Vec<f64>, f64),
    /// A contraction (outside when the reflection `(x, f)` beat the worst).
    Contract { outside: bool, reflected: f64 },
    /// The shrink of every vertex but the best towards it.
    Shrink,
    /// Finished.
    Done,
}

struct Simplex {
    /// Vertices with their fitnesses and evaluations, best first after
    /// every step (stable: earlier vertices first on ties).
    vertices: Vec<(Vec<f64>, f64, Option<Evaluation>)>,
    stage: Stage,
    /// Step of the current simplex, as a fraction of the gene ranges.
    step: f64,
    /// Restarts so far (odd: the initial vertices go the other way).
    restarts: u32,
    candidates: usize,
    budget: usize,
    /// `polish_min_step`: the size below which a simplex has collapsed.
    min_step: f64,
}

impl Simplex {
    fn sort(&mut self) {
        self.vertices.sort_by(|a, b| b.1.total_cmp(&a.1));
    }

    /// The centroid of every vertex but the worst.
    fn centroid(&self) -> Vec<f64> {
        let n = self.vertices.len() - 1;
        let mut c = vec![0.0; self.vertices[0].0.len()];
        for v in &self.vertices[..n] {
            for (ci, x) in c.iter_mut().zip(&v.0) {
                *ci += x;
            }
        }
        for ci in &mut c {
            *ci /= n as f64;
        }
        c
    }

    /// `c + t (x - c)`, repaired.
    fn along(space: &GeneSpace, c: &[f64], x: &[f64], t: f64) -> Vec<f64> {
        let mut g: Vec<f64> = c.iter().zip(x).map(|(c, x)| c + t * (x - c)).collect();
        space.repair(&mut g);
        g
    }

    /// The points this simplex needs next.
    fn ask(&self, space: &GeneSpace, free: &[usize]) -> Vec<Vec<f64>> {
        let worst = &self.vertices[self.vertices.len() - 1].0;
        match &self.stage {
            Stage::Init => {
                let best = &self.vertices[0].0;
                let sign = if self.restarts.is_multiple_of(2) {
                    1.0
                } else {
                    -1.0
                };
                free.iter()
                    .map(|&k| {
                        let g = &space.genes()[k];
                        let delta = sign * self.step * (g.hi - g.lo);
                        let mut x = best.clone();
                        // Inside the range: the other way at its end.
                        x[k] = if (g.lo..=g.hi).contains(&(x[k] + delta)) {
                            x[k] + delta
                        } else {
                            x[k] - delta
                        };
                        space.repair(&mut x);
                        x
                    })
                    .collect()
            }
            Stage::Reflect => vec![Self::along(space, &self.centroid(), worst, -REFLECT)],
            Stage::Expand(x, _) => vec![Self::along(space, &self.centroid(), x, EXPAND)],
            Stage::Contract { outside, .. } => {
                let c = self.centroid();
                let t = if *outside { -CONTRACT } else { CONTRACT };
                vec![Self::along(space, &c, worst, t * REFLECT)]
            }
            Stage::Shrink => {
                let best = &self.vertices[0].0;
                self.vertices[1..]
                    .iter()
                    .map(|v| Self::along(space, best, &v.0, SHRINK))
                    .collect()
            }
            Stage::Done => Vec::new(),
        }
    }

    /// The simplex after the points it asked for were evaluated.
    fn tell(&mut self, space: &GeneSpace, points: Vec<Vec<f64>>, evals: Vec<Evaluation>) {
        let last = self.vertices.len() - 1;
        let mut scored = points.into_iter().zip(evals).map(|(x, e)| {
            let f = fitness_of(&e);
            (x, f, Some(e))
        });
        let stage = std::mem::replace(&mut self.stage, Stage::Reflect);
        match stage {
            Stage::Init => {
                self.vertices.truncate(1);
                self.vertices.extend(scored);
            }
            Stage::Reflect => {
                let r = scored.next().expect("one point");
                if r.1 > self.vertices[0].1 {
                    self.stage = Stage::Expand(r.0.clone(), r.1);
                    // Kept in place of the worst unless the expansion beats it.
                    self.vertices[last] = r;
                } else if r.1 > self.vertices[last - 1].1 {
                    self.vertices[last] = r;
                } else {
                    self.stage = Stage::Contract {
                        outside: r.1 > self.vertices[last].1,
                        reflected: r.1,
                    };
                }
            }
            Stage::Expand(_, fr) => {
                let e = scored.next().expect("one point");
                if e.1 > fr {
                    self.vertices[last] = e;
                }
            }
            Stage::Contract { outside, reflected } => {
                let c = scored.next().expect("one point");
                let bar = if outside {
                    reflected
                } else {
                    self.vertices[last].1
                };
                if c.1 > bar || (outside && c.1 >= bar) {
                    self.vertices[last] = c;
                } else {
                    self.stage = Stage::Shrink;
                }
            }
            Stage::Shrink => {
                for (v, s) in self.vertices[1..].iter_mut().zip(scored) {
                    *v = s;
                }
            }
            Stage::Done => {}
        }
        if matches!(self.stage, Stage::Expand(..)) {
            // The centroid of an expansion is that of the simplex before the
            // reflection replaced its worst: keep the order until it is told.
            return;
        }
        self.sort();
        if matches!(self.stage, Stage::Reflect) && self.converged(space) {
            self.step *= 0.5;
            self.restarts += 1;
            self.stage = Stage::Init;
        }
    }

    /// Whether every vertex is within `step_floor` of the best.
    fn collapsed(&self, space: &GeneSpace, free: &[usize], step_floor: f64) -> bool {
        let best = &self.vertices[0].0;
        self.vertices[1..].iter().all(|v| {
            free.iter().all(|&k| {
                let g = &space.genes()[k];
                (v.0[k] - best[k]).abs() <= step_floor * (g.hi - g.lo)
            })
        })
    }

    fn converged(&self, space: &GeneSpace) -> bool {
        self.collapsed(space, &space.free_indices(), self.min_step)
    }
}

/// Nelder-Mead from each of `starts` (chromosome and its fitness at the
/// search fidelity), in lockstep (see the module doc); one result per
/// start, in order. `settings` give `polish_initial_step`,
/// `polish_min_step` and `polish_max_evaluations` (shared equally by the
/// starts).
pub fn nelder_mead<E: Evaluator + ?Sized>(
    space: &GeneSpace,
    settings: &GaSettings,
    evaluator: &E,
    cache: &mut FitnessCache,
    starts: &[(Chromosome, f64)],
) -> Vec<Polished> {
    let free = space.free_indices();
    let budget = settings.polish_max_evaluations / starts.len().max(1);
    let mut simplices: Vec<Simplex> = starts
        .iter()
        .map(|(c, f)| Simplex {
            vertices: vec![(c.genes.clone(), *f, None)],
            stage: if free.is_empty() {
                Stage::Done
            } else {
                Stage::Init
            },
            step: settings.polish_initial_step,
            restarts: 0,
            candidates: 0,
            budget,
            min_step: settings.polish_min_step,
        })
        .collect();
    loop {
        let mut asks: Vec<(usize, Vec<Vec<f64>>)> = Vec::new();
        for (i, s) in simplices.iter_mut().enumerate() {
            if matches!(s.stage, Stage::Init) && s.step < settings.polish_min_step {
                s.stage = Stage::Done;
            }
            if matches!(s.stage, Stage::Done) {
                continue;
            }
            let points = s.ask(space, &free);
            if s.candidates + points.len() > s.budget {
                // An unfinished expansion left the order unsorted.
                s.stage = Stage::Done;
                s.sort();
                continue;
            }
            s.candidates += points.len();
            asks.push((i, points));
        }
        if asks.is_empty() {
            break;
        }
        let batch: Vec<Chromosome> = asks
            .iter()
            .flat_map(|(_, p)| p.iter().cloned().map(Chromosome::new))
            .collect();
        let mut results = cache.evaluate(evaluator, &batch).into_iter();
        for (i, points) in asks {
            let evals: Vec<Evaluation> = results.by_ref().take(points.len()).collect();
            simplices[i].tell(space, points, evals);
        }
    }
    simplices
        .into_iter()
        .zip(starts)
        .map(|(s, (c, f))| {
            let (genes, fitness, evaluation) = s.vertices[0].clone();
            // The start wins ties: a polish returns it unless beaten.
            if fitness > *f {
                Polished {
                    chromosome: Chromosome::new(genes),
                    fitness,
                    evaluation,
                    candidates: s.candidates,
                }
            } else {
                Polished {
                    chromosome: c.clone(),
                    fitness: *f,
                    evaluation: None,
                    candidates: s.candidates,
                }
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluator::RayonEvaluator;
    use ftw_kinematics::TaskKind;
    use ftw_workspace::EstimatorSettings;

    /// Lengths (total 3) and limits of a planar 3-link arm (8 genes).
    fn space() -> GeneSpace {
        GeneSpace::new(3, TaskKind::PlanarPosition)
            .unwrap()
            .with_total_length(3.0)
            .unwrap()
    }

    fn evaluator(space: &GeneSpace) -> RayonEvaluator {
        RayonEvaluator::new(
            space.clone(),
            EstimatorSettings {
                grid: 0.1,
                orientations: 1,
                orientation_seed: 0,
                grid_shift: [0.0, 0.0],
            },
        )
    }

    /// Three starts: the middle of every range and two points off it.
    fn starts(space: &GeneSpace, e: &RayonEvaluator) -> Vec<(Chromosome, f64)> {
        let chromosomes: Vec<Chromosome> = [0.5, 0.3, 0.7]
            .iter()
            .map(|t| {
                let mut g: Vec<f64> = space
                    .genes()
                    .iter()
                    .enumerate()
                    .map(|(i, g)| g.lo + (t + 0.05 * i as f64).min(1.0) * (g.hi - g.lo))
                    .collect();
                space.repair(&mut g);
                Chromosome::new(g)
            })
            .collect();
        let f = e.evaluate(&chromosomes);
        chromosomes
            .into_iter()
            .zip(f.iter().map(fitness_of))
            .collect()
    }

    fn settings(budget: usize) -> GaSettings {
        GaSettings {
            polish_max_evaluations: budget,
            ..GaSettings::default()
        }
    }

    #[test]
    fn the_same_starts_give_the_same_polish_bit_for_bit() {
        let space = space();
        let e = evaluator(&space);
        let starts = starts(&space, &e);
        let run = || {
            nelder_mead(
                &space,
                &settings(300),
                &e,
                &mut FitnessCache::new(),
                &starts,
            )
            .into_iter()
            .map(|p| {
                let mut b: Vec<u64> = p.chromosome.genes.iter().map(|g| g.to_bits()).collect();
                b.push(p.fitness.to_bits());
                b.push(p.candidates as u64);
                b
            })
            .collect::<Vec<_>>()
        };
        assert_eq!(run(), run());
        // One batch or several: the cache only saves work.
        let mut warm = FitnessCache::new();
        let _ = nelder_mead(&space, &settings(100), &e, &mut warm, &starts);
        let again: Vec<u64> = nelder_mead(&space, &settings(300), &e, &mut warm, &starts)
            .iter()
            .flat_map(|p| p.chromosome.genes.iter().map(|g| g.to_bits()))
            .collect();
        assert_eq!(
            again,
            run()
                .into_iter()
                .flat_map(|b| b[..8].to_vec())
                .collect::<Vec<_>>()
        );
    }

    #[test]
    fn a_polish_is_never_worse_than_its_start_and_says_what_it_measured() {
        let space = space();
        let e = evaluator(&space);
        let starts = starts(&space, &e);
        let polished = nelder_mead(
            &space,
            &settings(600),
            &e,
            &mut FitnessCache::new(),
            &starts,
        );
        assert_eq!(polished.len(), starts.len());
        let mut improved = 0;
        for (p, (c, f)) in polished.iter().zip(&starts) {
            assert!(p.fitness >= *f, "{} < {f}", p.fitness);
            // The fitness is the search fidelity's of the chromosome returned.
            assert_eq!(fitness_of(&e.evaluate_one(&p.chromosome)), p.fitness);
            // Inside the bounds, and a point repair leaves as it is.
            for (x, g) in p.chromosome.genes.iter().zip(space.genes()) {
                assert!(
                    (g.lo..=g.hi).contains(x),
                    "{x} outside [{}, {}]",
                    g.lo,
                    g.hi
                );
            }
            let mut repaired = p.chromosome.genes.clone();
            space.repair(&mut repaired);
            assert_eq!(repaired, p.chromosome.genes);
            if p.fitness > *f {
                improved += 1;
                assert!(p.evaluation.is_some());
            } else {
                assert_eq!(&p.chromosome, c);
            }
        }
        assert!(improved > 0, "no start improved");
    }

    #[test]
    fn the_budget_is_shared_by_the_starts_and_respected() {
        let space = space();
        let e = evaluator(&space);
        let starts = starts(&space, &e);
        for budget in [1, 9, 50, 301] {
            let mut cache = FitnessCache::new();
            let polished = nelder_mead(&space, &settings(budget), &e, &mut cache, &starts);
            for p in &polished {
                assert!(
                    p.candidates <= budget / starts.len(),
                    "{budget}: {}",
                    p.candidates
                );
            }
            assert!(cache.evaluations() <= budget);
        }
        // Too small a share for a first simplex: the starts come back.
        let polished = nelder_mead(&space, &settings(9), &e, &mut FitnessCache::new(), &starts);
        for (p, (c, _)) in polished.iter().zip(&starts) {
            assert_eq!((&p.chromosome, p.candidates), (c, 0));
        }
    }
}

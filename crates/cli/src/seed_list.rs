//! The seeds of `ftw design --seeds` as the command line gives them
//! (`1..5`, `1,4,9`): parsed here, for `design.rs` (its argument) and
//! `seeds.rs` (the runs).

/// The most seeds one `--seeds` runs.
pub(crate) const MAX_SEEDS: usize = 100;

/// The seeds of `--seeds`, in the order given (one value to clap, not a
/// list of them).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SeedList(pub(crate) Vec<u64>);

/// `1..5` (both ends) or `1,4,9`: the seeds, in order, without repeats.
pub(crate) fn parse_seeds(text: &str) -> Result<SeedList, String> {
    let number = |t: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|_| format!("`{}` is not a seed (a whole number >= 0)", t.trim()))
    };
    let seeds: Vec<u64> = if let Some((a, b)) = text.split_once("..") {
        let (a, b) = (number(a)?, number(b.trim_start_matches('='))?);
        if b < a {
            return Err(format!("{a}..{b} is empty (the range includes both ends)"));
        }
        if b - a >= MAX_SEEDS as u64 {
            return Err(format!("at most {MAX_SEEDS} seeds, got {}", b - a + 1));
        }
        (a..=b).collect()
    } else {
        text.split(',').map(number).collect::<Result<_, _>>()?
    };
    let mut unique = seeds.clone();
    unique.sort_unstable();
    unique.dedup();
    if unique.len() != seeds.len() {
        return Err("a seed is given twice".to_string());
    }
    if seeds.len() > MAX_SEEDS {
        return Err(format!("at most {MAX_SEEDS} seeds, got {}", seeds.len()));
    }
    Ok(SeedList(seeds))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_ranges_or_lists_and_bad_ones_say_why() {
        assert_eq!(parse_seeds("1..5").unwrap().0, vec![1, 2, 3, 4, 5]);
        assert_eq!(parse_seeds("3,1,7").unwrap().0, vec![3, 1, 7]);
        assert_eq!(parse_seeds("4").unwrap().0, vec![4]);
        assert!(parse_seeds("5..1").unwrap_err().contains("empty"));
        assert!(parse_seeds("1,1").unwrap_err().contains("twice"));
        assert!(parse_seeds("0..100").unwrap_err().contains("at most 100"));
        assert!(parse_seeds("a..3")
            .unwrap_err()
            .contains("`a` is not a seed"));
    }
}

//! "Did you mean": the candidate nearest to a misspelt name.

use std::cell::Cell;

/// A file's allowance of "did you mean" searches, counted in names compared. A search costs
/// time in the number of names, so a file with a hundred thousand unknown names among a hundred
/// thousand states would take quadratic time; once [`Searches::MAX`] names have been compared,
/// the rest of a file's unknown names get the help without a search, and checking stays linear.
/// (A mission of ordinary size never comes near it: 1,000 unknown names among 1,000 states.)
#[derive(Debug)]
pub struct Searches(Cell<usize>);

impl Searches {
    pub const MAX: usize = 1 << 20;

    pub fn new() -> Self {
        Searches(Cell::new(Self::MAX))
    }

    /// `names` while the allowance lasts (taking their number from it), else `None`.
    pub fn allow<'a, T>(&self, names: &'a [T]) -> Option<&'a [T]> {
        let cost = names.len().max(1);
        let left = self.0.get();
        (left >= cost).then(|| {
            self.0.set(left - cost);
            names
        })
    }
}

impl Default for Searches {
    fn default() -> Self {
        Self::new()
    }
}

/// The candidate nearest to `name` by edit distance, if it is near enough to be a typo.
pub fn closest<'c>(name: &str, candidates: impl Iterator<Item = &'c str>) -> Option<&'c str> {
    // A search compares a misspelt name with up to a million candidates: the name's characters
    // and the distance's row are made once, the candidates' lengths counted without decoding
    // when they are ASCII (names nearly always are).
    let a: Vec<char> = name.chars().collect();
    let len = a.len();
    let limit = (len / 3).max(1);
    let mut b = Vec::new();
    let mut row = Vec::new();
    candidates
        // The distance is at least the difference in length.
        .filter(|c| char_len(c).abs_diff(len) <= limit)
        .map(|c| (edit_distance(&a, c, &mut b, &mut row), c))
        .filter(|&(d, _)| d <= limit)
        .min_by_key(|&(d, _)| d)
        .map(|(_, c)| c)
}

/// The number of characters of `s`.
fn char_len(s: &str) -> usize {
    if s.is_ascii() {
        s.len()
    } else {
        s.chars().count()
    }
}

// The one row of the dynamic programme has b.len() + 1 entries and j < b.len(): every index is
// in range by construction.
#[allow(clippy::indexing_slicing)]
fn edit_distance(a: &[char], b_str: &str, b: &mut Vec<char>, row: &mut Vec<usize>) -> usize {
    b.clear();
    b.extend(b_str.chars());
    row.clear();
    row.extend(0..=b.len());
    for (i, ca) in a.iter().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let next = (diag + usize::from(ca != cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            diag = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distances() {
        let d = |a: &str, b: &str| {
            let a: Vec<char> = a.chars().collect();
            edit_distance(&a, b, &mut Vec::new(), &mut Vec::new())
        };
        assert_eq!(d("approach", "aproach"), 1);
        assert_eq!(d("", "abc"), 3);
        assert_eq!(d("kitten", "sitting"), 3);
        assert_eq!(d("dié", "die"), 1);
        assert_eq!(char_len("dié"), 3);
        // The buffers carry nothing from one candidate to the next.
        assert_eq!(
            closest("finsh", ["abortive", "fnish", "finish"].into_iter()),
            Some("finish")
        );
        assert_eq!(
            closest("finsh", ["finish", "abort"].into_iter()),
            Some("finish")
        );
        assert_eq!(closest("xyz", ["finish", "abort"].into_iter()), None);
    }

    #[test]
    fn the_allowance_of_searches_runs_out() {
        let searches = Searches::new();
        let names = vec!["a"; 1000];
        for _ in 0..Searches::MAX / 1000 {
            assert_eq!(searches.allow(&names), Some(&names[..]));
        }
        assert_eq!(searches.allow(&names), None);
        // What is left still serves a smaller search.
        assert_eq!(searches.allow(&names[..10]), Some(&names[..10]));
    }
}

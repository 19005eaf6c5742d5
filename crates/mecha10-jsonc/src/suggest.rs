//! "Did you mean": the closest known name to a misspelt one.

/// The candidate closest to `unknown`, if one is close enough to be a likely typo.
///
/// Closeness is the optimal-string-alignment (restricted Damerau–Levenshtein) distance,
/// counted in characters and ignoring ASCII case, so a swapped pair of letters costs one
/// edit. A candidate qualifies when its distance is at most a third of the longer name's
/// length (and at least one edit is always allowed), which accepts `interval_sec` for
/// `interval_secs` but not `foo` for `bar`. Failing that, a candidate that the unknown name
/// abbreviates (a prefix of at least three characters: `prod` for `production`) qualifies.
/// Ties go to the earliest candidate.
///
/// ```
/// use mecha10_jsonc::suggest;
///
/// let fields = ["interval_secs", "topics", "behavior_name"];
/// assert_eq!(suggest("interval_sec", fields), Some("interval_secs"));
/// assert_eq!(suggest("tpoics", fields), Some("topics"));
/// assert_eq!(suggest("colour", fields), None);
/// assert_eq!(suggest("prod", ["dev", "production"]), Some("production"));
/// ```
pub fn suggest<'a>(
    unknown: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let unknown: Vec<char> = unknown.chars().map(|c| c.to_ascii_lowercase()).collect();
    let mut best: Option<(usize, &'a str)> = None;
    let mut seen = Vec::new();
    for candidate in candidates {
        seen.push(candidate);
        let lowered: Vec<char> = candidate.chars().map(|c| c.to_ascii_lowercase()).collect();
        let limit = (unknown.len().max(lowered.len()) / 3).max(1);
        let distance = edit_distance(&unknown, &lowered);
        if distance <= limit && best.is_none_or(|(d, _)| distance < d) {
            best = Some((distance, candidate));
        }
    }
    if best.is_none() && unknown.len() >= 3 {
        let prefix: String = unknown.iter().collect();
        return candidates_prefixed(&prefix, seen);
    }
    best.map(|(_, candidate)| candidate)
}

fn candidates_prefixed<'a>(prefix: &str, candidates: Vec<&'a str>) -> Option<&'a str> {
    candidates
        .into_iter()
        .find(|c| c.len() > prefix.len() && c.to_ascii_lowercase().starts_with(prefix))
}

/// Optimal string alignment distance: insertions, deletions, substitutions and
/// transpositions of adjacent characters each cost one.
pub(crate) fn edit_distance(a: &[char], b: &[char]) -> usize {
    // Three rolling rows instead of the full matrix: a transposition looks back two rows.
    let width = b.len() + 1;
    let mut before: Vec<usize> = vec![0; width];
    let mut previous: Vec<usize> = (0..width).collect();
    let mut current: Vec<usize> = vec![0; width];
    for i in 1..=a.len() {
        current[0] = i;
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut best = (previous[j] + 1)
                .min(current[j - 1] + 1)
                .min(previous[j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                best = best.min(before[j - 2] + 1);
            }
            current[j] = best;
        }
        std::mem::swap(&mut before, &mut previous);
        std::mem::swap(&mut previous, &mut current);
    }
    previous[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn distance(a: &str, b: &str) -> usize {
        let a: Vec<char> = a.chars().collect();
        let b: Vec<char> = b.chars().collect();
        edit_distance(&a, &b)
    }

    #[test]
    fn counts_edits() {
        assert_eq!(distance("", ""), 0);
        assert_eq!(distance("abc", ""), 3);
        assert_eq!(distance("", "abc"), 3);
        assert_eq!(distance("kitten", "sitting"), 3);
        assert_eq!(distance("interval_sec", "interval_secs"), 1);
        assert_eq!(distance("ab", "ba"), 1);
        assert_eq!(distance("speaker", "spaeker"), 1);
        assert_eq!(distance("ca", "abc"), 3);
        assert_eq!(distance("héllo", "hello"), 1);
    }

    #[test]
    fn suggests_the_closest_candidate() {
        let names = ["Sequence", "Selector", "Parallel"];
        assert_eq!(suggest("sequence", names), Some("Sequence"));
        assert_eq!(suggest("Selecter", names), Some("Selector"));
        assert_eq!(suggest("Paralel", names), Some("Parallel"));
        assert_eq!(suggest("Repeat", names), None);
    }

    #[test]
    fn scales_the_threshold_with_length() {
        assert_eq!(suggest("x", ["y"]), Some("y"));
        assert_eq!(suggest("ab", ["xy"]), None);
        assert_eq!(
            suggest("max_linear_sped", ["max_linear_speed"]),
            Some("max_linear_speed")
        );
        assert_eq!(suggest("publish", ["publishes"]), Some("publishes"));
        assert_eq!(suggest("foo", ["bar", "baz"]), None);
    }

    #[test]
    fn prefers_the_earliest_of_equally_close_candidates() {
        assert_eq!(suggest("cat", ["bat", "car"]), Some("bat"));
        assert_eq!(suggest("anything", std::iter::empty()), None);
    }
}

//! The language's keywords, in one table that the parser, the checks and the formatter share:
//! which words start a mission item or a task's statement, which can never be a name, and
//! which are keywords at all (never a unit after a number).

/// Where a keyword has its meaning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Starts a mission item (`robot`, `constraint`, `task`, ...); inside a task it means the
    /// task's `}` is missing.
    Item,
    /// Starts a statement of a task or a constraint block (`move`, `on`, `gain`, ...).
    Statement,
    /// Never a name, but starts no line: `mission`, the operators and sensors of guards, the
    /// words that join a motion (`to`, `via`, `within`, `when`).
    Reserved,
    /// Only a keyword in its place (`limits`, `normal`, `success`, ...): it may name a state or
    /// a constraint elsewhere.
    InPlace,
}

/// Every keyword, in the order of the grammar (docs/language.md).
pub const KEYWORDS: &[(&str, Kind)] = &[
    ("mission", Kind::Reserved),
    ("robot", Kind::Item),
    ("scene", Kind::Item),
    ("period", Kind::Item),
    ("actuator", Kind::Item),
    ("control", Kind::Item),
    ("operational", Kind::Item),
    ("weight", Kind::Item),
    ("blend", Kind::Item),
    ("slow_down", Kind::Item),
    ("alpha_max", Kind::Item),
    ("takeover", Kind::Item),
    ("at", Kind::InPlace),
    ("margin", Kind::InPlace),
    ("dwell", Kind::InPlace),
    ("filter_gain", Kind::Statement),
    ("armijo", Kind::InPlace),
    ("constraint", Kind::Item),
    ("default", Kind::InPlace),
    ("always", Kind::InPlace),
    ("gain", Kind::Statement),
    ("activate", Kind::Statement),
    ("release", Kind::Statement),
    ("when", Kind::Reserved),
    ("param", Kind::Item),
    ("task", Kind::Item),
    ("final", Kind::Item),
    ("success", Kind::InPlace),
    ("failure", Kind::InPlace),
    ("move", Kind::Statement),
    ("to", Kind::Reserved),
    ("via", Kind::Reserved),
    ("along", Kind::InPlace),
    ("tangent", Kind::InPlace),
    ("normal", Kind::InPlace),
    ("by", Kind::InPlace),
    ("trapezoid", Kind::InPlace),
    ("limits", Kind::InPlace),
    ("vmax", Kind::InPlace),
    ("amax", Kind::InPlace),
    ("wmax", Kind::InPlace),
    ("wamax", Kind::InPlace),
    ("hold", Kind::Statement),
    ("push", Kind::Statement),
    ("gains", Kind::InPlace),
    ("kp", Kind::InPlace),
    ("ki", Kind::InPlace),
    ("teleop", Kind::Statement),
    ("use", Kind::Statement),
    ("ignore", Kind::Statement),
    ("carry", Kind::Statement),
    ("none", Kind::InPlace),
    ("within", Kind::Reserved),
    ("of", Kind::InPlace),
    ("on", Kind::Statement),
    ("for", Kind::Reserved),
    ("done", Kind::Reserved),
    ("contact", Kind::Item),
    ("signal", Kind::Reserved),
    ("and", Kind::Reserved),
    ("or", Kind::Reserved),
    ("not", Kind::Reserved),
];

/// The keywords by their first letter (every keyword is lowercase ASCII): a word is compared
/// with the few that share its first letter, not with all sixty (the parser asks of every word).
fn by_letter() -> &'static [Vec<(&'static str, Kind)>; 26] {
    static TABLE: std::sync::OnceLock<[Vec<(&'static str, Kind)>; 26]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut table: [Vec<(&'static str, Kind)>; 26] = Default::default();
        for &(w, k) in KEYWORDS {
            if let Some(slot) = w
                .bytes()
                .next()
                .and_then(|c| table.get_mut(usize::from(c.wrapping_sub(b'a'))))
            {
                slot.push((w, k));
            }
        }
        table
    })
}

fn kind(word: &str) -> Option<Kind> {
    let first = word.bytes().next()?;
    by_letter()
        .get(usize::from(first.wrapping_sub(b'a')))?
        .iter()
        .find(|(w, _)| *w == word)
        .map(|&(_, k)| k)
}

/// A keyword of the language: never a unit, whatever follows a number.
pub fn is_keyword(word: &str) -> bool {
    kind(word).is_some()
}

/// A word that starts a mission item.
pub fn is_item_word(word: &str) -> bool {
    kind(word) == Some(Kind::Item)
}

/// A word that starts a line: a mission item or a statement (the formatter breaks before it).
pub fn starts_line(word: &str) -> bool {
    matches!(kind(word), Some(Kind::Item | Kind::Statement))
}

/// A word that starts an item or a statement, or an operator of guards: never a name (of a
/// state, a constraint, a parameter), so that a missing value or name is reported where it is
/// missing. The other keywords only mean something in their place (`limits`, `normal`, ...).
pub fn is_reserved(word: &str) -> bool {
    matches!(
        kind(word),
        Some(Kind::Item | Kind::Statement | Kind::Reserved)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_keyword_once_and_the_sets_nest() {
        for (k, (w, _)) in KEYWORDS.iter().enumerate() {
            assert!(
                !KEYWORDS[k + 1..].iter().any(|(x, _)| x == w),
                "`{w}` twice"
            );
            assert!(!is_item_word(w) || starts_line(w));
            assert!(!starts_line(w) || is_reserved(w));
            assert!(!is_reserved(w) || is_keyword(w));
        }
        assert!(is_item_word("task") && !is_item_word("move") && starts_line("move"));
        assert!(is_reserved("and") && !starts_line("and"));
        assert!(is_keyword("limits") && !is_reserved("limits"));
        assert!(!is_keyword("approach"));
        assert!(!is_keyword("") && !is_keyword("Task") && !is_keyword("_on") && !is_keyword("é"));
        // The table by first letter holds every keyword.
        assert!(KEYWORDS.iter().all(|(w, k)| kind(w) == Some(*k)));
        assert!(
            KEYWORDS
                .iter()
                .all(|(w, _)| w.bytes().all(|c| c.is_ascii_lowercase() || c == b'_'))
        );
    }
}

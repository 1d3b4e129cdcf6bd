//! The mutator: a seeded generator and the edits it makes to an input (bytes flipped, ranges
//! deleted, duplicated or spliced from another input, tokens of the corpus inserted), so that
//! a run is reproducible from its seed.

/// SplitMix64: small, fast and good enough to pick edits.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n` > 0; 0 when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }

    pub fn chance(&mut self, one_in: usize) -> bool {
        self.below(one_in) == 0
    }
}

/// Values that break parsers: extreme and non-finite numbers, odd characters.
pub const SPECIALS: &[&str] = &[
    "0",
    "-0",
    "-0.0",
    "1",
    "-1",
    "1e308",
    "-1e308",
    "1e309",
    "1e-300",
    "5e-324",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "Infinity",
    "null",
    "true",
    "false",
    "4294967296",
    "18446744073709551616",
    "-9223372036854775809",
    "0.1",
    "1e",
    "1.",
    ".5",
    "+1",
    "0x10",
    "\"",
    "\\",
    "\n",
    "\r\n",
    "\t",
    "\u{a0}",
    "\u{feff}",
    "é",
    "\u{0}",
    "\u{2028}",
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    ";",
    "//",
    "/*",
    "*/",
    "<",
    ">",
    "<=",
    "->",
    "=",
    "#",
    " ",
];

/// The words and punctuation of `text`, to insert elsewhere.
pub fn tokens(text: &[u8]) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < text.len() {
        let start = k;
        let word = |c: u8| c.is_ascii_alphanumeric() || c == b'_' || c == b'.';
        if word(text[k]) {
            while k < text.len() && word(text[k]) {
                k += 1;
            }
        } else {
            k += 1;
        }
        let t = &text[start..k];
        if !t.iter().all(u8::is_ascii_whitespace) {
            out.push(t.to_vec());
        }
    }
    out.sort();
    out.dedup();
    out
}

/// Edits `input` one to eight times; `other` is another input of the corpus (for splicing),
/// `dictionary` tokens to insert; the result is at most `max_len` bytes.
pub fn mutate(
    rng: &mut Rng,
    input: &mut Vec<u8>,
    other: &[u8],
    dictionary: &[Vec<u8>],
    max_len: usize,
) {
    for _ in 0..1 + rng.below(8) {
        edit(rng, input, other, dictionary);
    }
    input.truncate(max_len);
}

fn edit(rng: &mut Rng, s: &mut Vec<u8>, other: &[u8], dictionary: &[Vec<u8>]) {
    let len = s.len();
    let at = rng.below(len + 1);
    match rng.below(11) {
        // A bit flipped.
        0 if len > 0 => {
            let k = rng.below(len);
            s[k] ^= 1 << rng.below(8);
        }
        // A byte replaced.
        1 if len > 0 => {
            let k = rng.below(len);
            s[k] = rng.next_u64() as u8;
        }
        // A range deleted.
        2 if len > 0 => {
            let n = 1 + rng.below(16.min(len - at.min(len - 1)));
            let start = at.min(len - 1);
            s.drain(start..(start + n).min(len));
        }
        // Random bytes inserted.
        3 => {
            let bytes: Vec<u8> = (0..1 + rng.below(8))
                .map(|_| rng.next_u64() as u8)
                .collect();
            s.splice(at..at, bytes);
        }
        // A special value inserted.
        4 => {
            let v = SPECIALS[rng.below(SPECIALS.len())].as_bytes();
            s.splice(at..at, v.iter().copied());
        }
        // A token of the corpus inserted, or put in place of the word at `at`.
        5 | 6 if !dictionary.is_empty() => {
            let t = dictionary[rng.below(dictionary.len())].clone();
            let (a, b) = word_at(s, at);
            if rng.chance(2) && a < b {
                s.splice(a..b, t);
            } else {
                s.splice(at..at, t);
            }
        }
        // A number replaced by a special one.
        7 => {
            if let Some((a, b)) = number_near(s, at) {
                let v = SPECIALS[rng.below(20)].as_bytes();
                s.splice(a..b, v.iter().copied());
            }
        }
        // A range of this input duplicated.
        8 if len > 0 => {
            let start = rng.below(len);
            let n = 1 + rng.below((len - start).min(256));
            let chunk = s[start..start + n].to_vec();
            let to = rng.below(len + 1);
            s.splice(to..to, chunk);
        }
        // A range of another input spliced in.
        9 if !other.is_empty() => {
            let start = rng.below(other.len());
            let n = 1 + rng.below((other.len() - start).min(512));
            s.splice(at..at, other[start..start + n].iter().copied());
        }
        // The end cut off.
        10 => s.truncate(at),
        _ => {}
    }
}

/// The word (letters, digits, `_`, `.`) around byte `at`, as a range (empty between words).
fn word_at(s: &[u8], at: usize) -> (usize, usize) {
    let word = |c: u8| c.is_ascii_alphanumeric() || c == b'_' || c == b'.';
    let (mut a, mut b) = (at.min(s.len()), at.min(s.len()));
    while a > 0 && word(s[a - 1]) {
        a -= 1;
    }
    while b < s.len() && word(s[b]) {
        b += 1;
    }
    (a, b)
}

/// The first number at or after `at` (wrapping to the start), as a range.
fn number_near(s: &[u8], at: usize) -> Option<(usize, usize)> {
    let num = |c: u8| c.is_ascii_digit() || c == b'.' || c == b'-' || c == b'e';
    let start = (at..s.len())
        .chain(0..at.min(s.len()))
        .find(|&k| s[k].is_ascii_digit())?;
    let (mut a, mut b) = (start, start);
    while a > 0 && num(s[a - 1]) {
        a -= 1;
    }
    while b < s.len() && num(s[b]) {
        b += 1;
    }
    Some((a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_seed_makes_the_same_edits() {
        let dict = tokens(b"mission \"m\" { task a { hold } }");
        let run = |seed| {
            let mut rng = Rng::new(seed);
            let mut s = b"mission \"m\" { period 10 ms }".to_vec();
            for _ in 0..100 {
                mutate(&mut rng, &mut s, b"task b { }", &dict, 4096);
            }
            s
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    #[test]
    fn edits_stay_within_the_length_and_never_panic() {
        let mut rng = Rng::new(1);
        let dict = tokens(b"a b 1.5 ( )");
        for _ in 0..20_000 {
            let mut s: Vec<u8> = (0..rng.below(40)).map(|_| rng.next_u64() as u8).collect();
            mutate(&mut rng, &mut s, b"xyz", &dict, 64);
            assert!(s.len() <= 64);
        }
    }

    #[test]
    fn tokens_are_words_and_punctuation() {
        assert_eq!(
            tokens(b"move to (1.5 m)"),
            [&b"("[..], b")", b"1.5", b"m", b"move", b"to"]
        );
    }
}

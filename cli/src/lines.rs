//! A text's byte offsets as lines and columns, the columns counted in characters, UTF-8 bytes
//! or UTF-16 code units: the positions `wmm check --format json|sarif` and `wmm lsp` report.

/// What a column counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    Chars,
    Utf8,
    Utf16,
}

impl Unit {
    fn width(self, c: char) -> usize {
        match self {
            Unit::Chars => 1,
            Unit::Utf8 => c.len_utf8(),
            Unit::Utf16 => c.len_utf16(),
        }
    }
}

pub struct Lines<'s> {
    src: &'s str,
    starts: Vec<usize>,
    unit: Unit,
}

impl<'s> Lines<'s> {
    pub fn new(src: &'s str, unit: Unit) -> Self {
        let mut starts = vec![0];
        starts.extend(src.match_indices('\n').map(|(k, _)| k + 1));
        Lines { src, starts, unit }
    }

    /// `at` clamped into the text and back to a character boundary.
    pub fn clamp(&self, at: usize) -> usize {
        let mut at = at.min(self.src.len());
        while !self.src.is_char_boundary(at) {
            at -= 1;
        }
        at
    }

    /// (line, column), both 0-based, of byte `at` ([`Lines::clamp`]ed).
    pub fn position(&self, at: usize) -> (usize, usize) {
        let at = self.clamp(at);
        let line = self.starts.partition_point(|&s| s <= at) - 1;
        let start = self.starts[line];
        let column = self.src[start..at]
            .chars()
            .map(|c| self.unit.width(c))
            .sum();
        (line, column)
    }

    /// The byte offset of the 0-based (line, column): its line's end past it, the text's end
    /// past the last line.
    pub fn offset(&self, line: usize, column: usize) -> usize {
        let Some(&start) = self.starts.get(line) else {
            return self.src.len();
        };
        let end = self
            .starts
            .get(line + 1)
            .map_or(self.src.len(), |&e| e.saturating_sub(1));
        let mut width = 0;
        for (k, c) in self.src[start..end].char_indices() {
            if width >= column {
                return start + k;
            }
            width += self.unit.width(c);
        }
        end
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_count_characters_bytes_or_utf16_units_both_ways() {
        let l = Lines::new("ab\nçd\n\nx", Unit::Chars);
        assert_eq!(l.position(0), (0, 0));
        assert_eq!(l.position(2), (0, 2));
        assert_eq!(l.position(3), (1, 0));
        // `ç` is two bytes: `d` is the second character.
        assert_eq!(l.position(5), (1, 1));
        // Inside a character: its start.
        assert_eq!(l.position(4), (1, 0));
        assert_eq!(l.position(7), (2, 0));
        assert_eq!(l.position(8), (3, 0));
        assert_eq!(l.position(99), (3, 1));
        let src = "ab\n𝄞ç x\n";
        let l16 = Lines::new(src, Unit::Utf16);
        let l8 = Lines::new(src, Unit::Utf8);
        // `x` is at byte 10: after 𝄞 (4 bytes, 2 units), ç (2 bytes, 1 unit) and a space.
        let x = src.find('x').expect("x");
        assert_eq!(l16.position(x), (1, 4));
        assert_eq!(l8.position(x), (1, 7));
        assert_eq!(l16.offset(1, 4), x);
        assert_eq!(l8.offset(1, 7), x);
        // Past the line's end: its end; past the text: its end.
        assert_eq!(l16.offset(0, 99), 2);
        assert_eq!(l16.offset(9, 0), src.len());
    }
}

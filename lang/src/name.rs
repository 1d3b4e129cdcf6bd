//! Names and unit spellings as the AST holds them: shared, not copied. The parser interns every
//! name of a file, so the hundred-thousandth `speed`, `mm` or `t41` points at the allocation of
//! the first (a `String` per occurrence was most of a large mission's allocations).

use std::{cell::RefCell, collections::HashSet, fmt, ops::Deref, sync::Arc};

/// A name as written (an identifier, a unit's spelling): a shared string.
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Name(Arc<str>);

impl Name {
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl Deref for Name {
    type Target = str;

    fn deref(&self) -> &str {
        &self.0
    }
}

impl std::borrow::Borrow<str> for Name {
    fn borrow(&self) -> &str {
        &self.0
    }
}

impl AsRef<str> for Name {
    fn as_ref(&self) -> &str {
        &self.0
    }
}

impl fmt::Debug for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&*self.0, f)
    }
}

impl fmt::Display for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl PartialEq<str> for Name {
    fn eq(&self, other: &str) -> bool {
        &*self.0 == other
    }
}

impl PartialEq<&str> for Name {
    fn eq(&self, other: &&str) -> bool {
        &*self.0 == *other
    }
}

impl PartialEq<Name> for &str {
    fn eq(&self, other: &Name) -> bool {
        *self == &*other.0
    }
}

impl PartialEq<Name> for str {
    fn eq(&self, other: &Name) -> bool {
        self == &*other.0
    }
}

impl From<&str> for Name {
    fn from(s: &str) -> Self {
        Name(Arc::from(s))
    }
}

impl From<Name> for String {
    fn from(n: Name) -> Self {
        n.0.to_string()
    }
}

/// A hash for short names, much cheaper than the standard SipHash (no protection against
/// crafted collisions is needed for the names of one file: at worst a lookup gets slower).
/// The multiply-rotate scheme of rustc's `FxHasher`, eight bytes at a time.
#[derive(Debug, Default, Clone, Copy)]
pub struct FxHasher(u64);

const SEED: u64 = 0x51_7c_c1_b7_27_22_0a_95;

impl FxHasher {
    fn add(&mut self, word: u64) {
        self.0 = (self.0.rotate_left(5) ^ word).wrapping_mul(SEED);
    }
}

impl std::hash::Hasher for FxHasher {
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut w = [0u8; 8];
            w.copy_from_slice(c);
            self.add(u64::from_le_bytes(w));
        }
        let rest = chunks.remainder();
        let mut w = [0u8; 8];
        if let Some(d) = w.get_mut(..rest.len()) {
            d.copy_from_slice(rest);
        }
        self.add(u64::from_le_bytes(w) ^ ((rest.len() as u64) << 59));
    }

    fn write_u8(&mut self, i: u8) {
        self.add(u64::from(i));
    }

    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

/// A `HashMap`/`HashSet` hasher for names and spans: [`FxHasher`].
pub type FxBuild = std::hash::BuildHasherDefault<FxHasher>;

thread_local! {
    /// The names of the file being parsed (emptied when its parse ends).
    static NAMES: RefCell<HashSet<Name, FxBuild>> = RefCell::new(HashSet::default());
}

/// `s` as a [`Name`]: the one already made for the same spelling in this parse, else a new one.
pub(crate) fn intern(s: &str) -> Name {
    NAMES.with(|names| {
        let mut names = names.borrow_mut();
        if let Some(n) = names.get(s) {
            return n.clone();
        }
        let n = Name::from(s);
        names.insert(n.clone());
        n
    })
}

/// Forgets the interned names (the AST keeps the ones it holds).
/// How many spellings are interned.
pub(crate) fn interned() -> usize {
    NAMES.with(|names| names.borrow().len())
}

pub(crate) fn forget_interned() {
    NAMES.with(|names| *names.borrow_mut() = HashSet::default());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_spelling_is_one_allocation_until_forgotten() {
        let (a, b) = (intern("speed"), intern("speed"));
        assert!(Arc::ptr_eq(&a.0, &b.0));
        assert_eq!(a, "speed");
        assert_eq!(format!("{a:?} {a}"), "\"speed\" speed");
        assert!(!Arc::ptr_eq(&a.0, &intern("speeds").0));
        forget_interned();
        let c = intern("speed");
        assert!(!Arc::ptr_eq(&a.0, &c.0));
        assert_eq!(a, c);
    }
}

//! Every diagnostic the language reports, one constructor per stable code, in a catalogue per
//! area (as oxc and ruff keep theirs): the code, its message, its labels and its help are
//! written once, here; a check only says what it found and where.

pub mod check;
pub mod parse;

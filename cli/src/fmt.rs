//! `wmm fmt FILE... [--check]`: rewrites mission files in the canonical layout, or with
//! `--check` only says which ones are not (exit 1), for CI.

use std::path::PathBuf;

use crate::{exit::Exit, load};

pub fn fmt(files: &[PathBuf], check: bool) -> Exit {
    let mut exit = Exit::Success;
    for file in files {
        let src = match load::read(file) {
            Ok(s) => s,
            Err(e) => return e,
        };
        let formatted = match wmm_lang::fmt::format(&src) {
            Ok(f) => f,
            Err(diags) => {
                eprint!(
                    "{}",
                    load::rendered(&diags, &file.display().to_string(), &src)
                );
                eprintln!(
                    "error: `{}` has syntax errors: not formatted",
                    file.display()
                );
                exit = Exit::InvalidInput;
                continue;
            }
        };
        if load::is_stdin(file) && !check {
            // From standard input: the formatted text to standard output, changed or not.
            match crate::exit::write_stdout(&formatted) {
                Exit::Success => continue,
                e => return e,
            }
        }
        if formatted == src {
            continue;
        }
        if check {
            if crate::exit::write_stdout(&format!("{} is not formatted\n", file.display()))
                == Exit::Io
            {
                return Exit::Io;
            }
            exit = Exit::InvalidInput;
        } else if let Err(e) = std::fs::write(file, formatted) {
            eprintln!("error: cannot write `{}`: {e}", file.display());
            return Exit::Io;
        } else {
            eprintln!("formatted {}", file.display());
        }
    }
    exit
}

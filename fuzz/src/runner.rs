//! The loop: pick an input of the corpus, mutate it, run the target under `catch_unwind` and a
//! watchdog, keep what is new, save what fails.

use std::{
    collections::HashSet,
    panic::AssertUnwindSafe,
    path::Path,
    sync::{
        Arc, Mutex,
        atomic::{AtomicBool, AtomicU64, Ordering},
    },
    time::{Duration, Instant},
};

use crate::{
    mutate::{Rng, mutate, tokens},
    targets::{Files, Target},
};

/// An input slower than this is a failure.
pub const SLOW: Duration = Duration::from_secs(1);
/// An input still running after this long is a hang: the run is aborted, the input saved.
pub const HANG: Duration = Duration::from_secs(10);
/// The most inputs kept in a corpus.
const MAX_CORPUS: usize = 4096;
/// The most failures of one target listed (all are counted and saved up to this many).
const MAX_LISTED: usize = 10;

#[derive(Debug, Clone, Copy)]
pub struct Limits {
    pub seconds: f64,
    pub inputs: u64,
}

#[derive(Debug, Default)]
pub struct Report {
    pub inputs: u64,
    pub seconds: f64,
    pub panics: u64,
    pub violations: u64,
    pub slow: u64,
    pub max_ms: f64,
    pub corpus: usize,
    pub failures: Vec<String>,
}

/// Panics inside a target are caught and reported by the runner (the default hook would print
/// each one); any other panic is printed as usual. Installed once.
pub fn quiet_panics() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !IN_TARGET.with(std::cell::Cell::get) {
                return default(info);
            }
            let msg = info
                .payload()
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| info.payload().downcast_ref::<String>().cloned())
                .unwrap_or_default();
            let at = info
                .location()
                .map(|l| format!("{}:{}", l.file(), l.line()))
                .unwrap_or_default();
            LAST_PANIC.with(|p| *p.borrow_mut() = format!("{msg} at {at}"));
        }));
    });
}

thread_local! {
    static LAST_PANIC: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
    static IN_TARGET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// What one input does: "ok", "panic: …" or "property: …".
fn verdict(target: &Target, files: &Files, input: &[u8]) -> Result<u64, String> {
    IN_TARGET.with(|f| f.set(true));
    let result = std::panic::catch_unwind(AssertUnwindSafe(|| (target.run)(files, input)));
    IN_TARGET.with(|f| f.set(false));
    match result {
        Ok(Ok(sig)) => Ok(sig),
        Ok(Err(property)) => Err(format!("property: {property}")),
        Err(_) => Err(format!(
            "panic: {}",
            LAST_PANIC.with(|p| p.borrow().clone())
        )),
    }
}

pub fn replay(target: &Target, files: &Files, input: &[u8]) -> String {
    quiet_panics();
    let t = Instant::now();
    match verdict(target, files, input) {
        Ok(sig) => format!(
            "ok (signature {sig:016x}) in {:.1} ms",
            t.elapsed().as_secs_f64() * 1e3
        ),
        Err(e) => e,
    }
}

/// The watchdog's view of the input in progress.
struct Watch {
    /// When the current input started, ms since the run began (u64::MAX: none running).
    started_ms: AtomicU64,
    input: Mutex<Vec<u8>>,
    done: AtomicBool,
}

pub fn fuzz(
    target: &Target,
    files: &Files,
    seed: u64,
    limits: &Limits,
    artifacts: &Path,
) -> Report {
    let mut rng = Rng::new(seed);
    let mut corpus: Vec<Vec<u8>> = target.seeds.clone();
    if corpus.is_empty() {
        corpus.push(Vec::new());
    }
    let mut dictionary: Vec<Vec<u8>> = corpus.iter().flat_map(|s| tokens(s)).collect();
    dictionary.sort();
    dictionary.dedup();
    let mut seen: HashSet<u64> = HashSet::new();
    let mut report = Report::default();
    let begin = Instant::now();
    let watch = Arc::new(Watch {
        started_ms: AtomicU64::new(u64::MAX),
        input: Mutex::new(Vec::new()),
        done: AtomicBool::new(false),
    });
    let watchdog = {
        let watch = Arc::clone(&watch);
        let (name, artifacts) = (target.name, artifacts.to_path_buf());
        std::thread::spawn(move || {
            while !watch.done.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(200));
                let started = watch.started_ms.load(Ordering::Relaxed);
                let now = begin.elapsed().as_millis() as u64;
                if started != u64::MAX && now.saturating_sub(started) > HANG.as_millis() as u64 {
                    let input = watch.input.lock().map(|i| i.clone()).unwrap_or_default();
                    let path = artifacts.join(format!("{name}-hang.bin"));
                    let _ = std::fs::write(&path, input);
                    eprintln!(
                        "{name}: an input has run for more than {} s: saved as {}; aborting",
                        HANG.as_secs(),
                        path.display()
                    );
                    std::process::exit(3);
                }
            }
        })
    };
    // The seeds first, as they are; then mutations.
    let mut next_seed = 0;
    while report.inputs < limits.inputs && begin.elapsed().as_secs_f64() < limits.seconds {
        let seeded = next_seed < target.seeds.len();
        let input = if seeded {
            next_seed += 1;
            corpus[next_seed - 1].clone()
        } else {
            let mut s = corpus[rng.below(corpus.len())].clone();
            let other = &corpus[rng.below(corpus.len())];
            mutate(&mut rng, &mut s, other, &dictionary, target.max_len);
            s
        };
        if let Ok(mut slot) = watch.input.lock() {
            slot.clear();
            slot.extend_from_slice(&input);
        }
        let t = Instant::now();
        watch
            .started_ms
            .store(begin.elapsed().as_millis() as u64, Ordering::Relaxed);
        let result = verdict(target, files, &input);
        watch.started_ms.store(u64::MAX, Ordering::Relaxed);
        let took = t.elapsed();
        report.inputs += 1;
        report.max_ms = report.max_ms.max(took.as_secs_f64() * 1e3);
        let failure = match result {
            Ok(sig) => {
                if seen.insert(sig) && !seeded && corpus.len() < MAX_CORPUS {
                    corpus.push(input.clone());
                }
                (took > SLOW).then(|| {
                    report.slow += 1;
                    ("slow", format!("slow: {:.0} ms", took.as_secs_f64() * 1e3))
                })
            }
            Err(e) if e.starts_with("panic") => {
                report.panics += 1;
                Some(("panic", e))
            }
            Err(e) => {
                report.violations += 1;
                Some(("property", e))
            }
        };
        if let Some((kind, what)) = failure
            && report.failures.len() < MAX_LISTED
        {
            let path = artifacts.join(format!("{}-{kind}-{}.bin", target.name, report.inputs));
            let _ = std::fs::write(&path, &input);
            report.failures.push(format!("{what} ({})", path.display()));
        }
    }
    watch.done.store(true, Ordering::Relaxed);
    let _ = watchdog.join();
    report.seconds = begin.elapsed().as_secs_f64();
    report.corpus = corpus.len();
    report
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::targets::{self, Outcome};

    fn target(run: fn(&Files, &[u8]) -> Outcome, seed: &[u8]) -> Target {
        Target {
            name: "test",
            about: "",
            seeds: vec![seed.to_vec()],
            max_len: 64,
            run,
        }
    }

    fn panics_on_x(_: &Files, input: &[u8]) -> Outcome {
        assert!(!input.contains(&b'X'), "found an X");
        Ok(input.len() as u64)
    }

    fn short(_: &Files, input: &[u8]) -> Outcome {
        if input.len() > 10 {
            Err(format!("{} bytes", input.len()))
        } else {
            Ok(input.len() as u64)
        }
    }

    fn slow(_: &Files, _: &[u8]) -> Outcome {
        std::thread::sleep(SLOW + Duration::from_millis(100));
        Ok(0)
    }

    fn artifacts(tag: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("wmm-fuzz-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a temporary folder");
        dir
    }

    #[test]
    fn panics_broken_properties_and_slow_inputs_are_caught_saved_and_replayed() {
        quiet_panics();
        let files = Files::load().expect("the repository's files");
        let limits = Limits {
            seconds: 60.0,
            inputs: 20_000,
        };
        let dir = artifacts("caught");
        let t = target(panics_on_x, b"abc");
        let r = fuzz(&t, &files, 1, &limits, &dir);
        assert_eq!(r.inputs, 20_000);
        assert!(r.panics > 0, "{r:?}");
        assert!(
            r.failures[0].starts_with("panic: found an X at "),
            "{}",
            r.failures[0]
        );
        let saved = std::fs::read_dir(&dir).expect("artifacts").count();
        assert_eq!(saved, r.failures.len());
        let first = std::fs::read_dir(&dir)
            .expect("artifacts")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .next()
            .expect("one");
        let input = std::fs::read(first).expect("readable");
        assert!(replay(&t, &files, &input).starts_with("panic: found an X"));
        let r = fuzz(&target(short, b"abc"), &files, 1, &limits, &dir);
        assert!(r.violations > 0 && r.panics == 0, "{r:?}");
        let one = Limits {
            seconds: 60.0,
            inputs: 1,
        };
        let r = fuzz(&target(slow, b"abc"), &files, 1, &one, &dir);
        assert_eq!((r.inputs, r.slow), (1, 1), "{r:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn every_target_takes_its_seeds_and_their_mutations_cleanly() {
        // A short run of each target, as CI's longer one: the seeds themselves and 500
        // mutations pass (the campaign's figures are in docs/fuzzing.md).
        quiet_panics();
        let files = Files::load().expect("the repository's files");
        let dir = artifacts("clean");
        for t in targets::all(&files) {
            assert!(!t.seeds.is_empty(), "{}: no seeds", t.name);
            let limits = Limits {
                seconds: 60.0,
                inputs: t.seeds.len() as u64 + 500,
            };
            let r = fuzz(&t, &files, 11, &limits, &dir);
            assert_eq!(
                r.panics + r.violations + r.slow,
                0,
                "{}: {:?}",
                t.name,
                r.failures
            );
            assert!(
                r.corpus > t.seeds.len().min(4000),
                "{}: nothing new",
                t.name
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

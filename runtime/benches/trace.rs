//! Writing a trace: push_slide's run (23.9 s: 2 388 ticks of `/wmm/state`, `/wmm/plot`, `/tf`
//! and `/joint_states`, its events, the scene), recorded once, then written into memory as
//! `wmm run --trace` writes it, in JSON or Protobuf, with each chunk compression, on the calling
//! thread and (as `wmm run` writes it) on a thread of its own. Target (issue 25): zstd at most a
//! third of the uncompressed size, its writing within 10 % of the uncompressed one's.
//!
//!     cargo bench -p wmm-runtime --bench trace

// The sizes are printed beside the times.
#![allow(clippy::print_stderr)]

use std::{
    io::{Cursor, Seek, Write},
    path::Path,
    sync::{Arc, Mutex},
};

use criterion::{Criterion, criterion_group, criterion_main};
use wmm_runtime::{
    backend::sim::{Sim, SimConfig},
    files::project,
    trace::{
        Event, Sample, TraceError, TraceSink,
        mcap::{Compression, McapTrace},
        wire::Encoding,
    },
};

/// Every sample and event of a run, kept.
#[derive(Default)]
struct Keep {
    samples: Vec<Sample>,
    events: Vec<Event>,
}

impl TraceSink for Keep {
    fn event(&mut self, event: &Event) -> Result<(), TraceError> {
        self.events.push(event.clone());
        Ok(())
    }
    fn sample(&mut self, sample: &Sample) -> Result<(), TraceError> {
        self.samples.push(sample.clone());
        Ok(())
    }
}

/// A file in memory that the writing thread can own.
#[derive(Clone, Default)]
struct Shared(Arc<Mutex<Cursor<Vec<u8>>>>);

impl Write for Shared {
    fn write(&mut self, data: &[u8]) -> std::io::Result<usize> {
        self.0.lock().expect("not poisoned").write(data)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for Shared {
    fn seek(&mut self, to: std::io::SeekFrom) -> std::io::Result<u64> {
        self.0.lock().expect("not poisoned").seek(to)
    }
}

/// Writes the run's trace, on this thread or on one of its own (as `wmm run` does); its size.
fn write(
    p: &project::Project,
    run: &Keep,
    compression: Compression,
    background: bool,
    encoding: Encoding,
) -> usize {
    let out = Shared(Arc::new(Mutex::new(Cursor::new(Vec::with_capacity(
        8 << 20,
    )))));
    let t = McapTrace::encoded(out.clone(), &Default::default(), compression, encoding)
        .and_then(|t| t.with_robot(&p.model, p.scene.as_ref()))
        .expect("a trace");
    let mut t = if background { t.in_background() } else { t };
    let mut events = run.events.iter().peekable();
    for s in &run.samples {
        while let Some(e) = events.next_if(|e| e.t <= s.t) {
            t.event(e).expect("written");
        }
        t.sample(s).expect("written");
    }
    t.finish().expect("finished");
    out.0.lock().expect("not poisoned").get_ref().len()
}

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let path = Path::new("missions/push_slide.wmm");
    let src = std::fs::read_to_string(root.join(path)).expect("readable");
    let mut read = |p: &Path| std::fs::read_to_string(root.join(p)).map_err(|e| e.to_string());
    let p = project::load(path, src, &[], &mut read)
        .project
        .expect("push_slide loads");
    let mut sim = Sim::new(
        &p.model,
        p.scene.as_ref(),
        SimConfig::for_mission(&p.model, &p.mission),
    );
    let mut run = Keep::default();
    wmm_runtime::run_in(
        &p.mission,
        &p.model,
        &wmm_runtime::World {
            scene: p.scene.as_ref(),
            inputs: &p.inputs,
        },
        &mut sim,
        &mut run,
        &wmm_runtime::RunConfig::default(),
    )
    .expect("runs");
    let none = write(&p, &run, Compression::None, false, Encoding::Json);
    let mut group = c.benchmark_group("trace");
    group.sample_size(20);
    let json = Encoding::Json;
    for (name, compression, background, encoding) in [
        ("none", Compression::None, false, json),
        ("lz4", Compression::Lz4, false, json),
        ("zstd", Compression::Zstd, false, json),
        (
            "none_protobuf",
            Compression::None,
            false,
            Encoding::Protobuf,
        ),
        ("none_background", Compression::None, true, json),
        ("zstd_background", Compression::Zstd, true, json),
        (
            "zstd_background_protobuf",
            Compression::Zstd,
            true,
            Encoding::Protobuf,
        ),
    ] {
        let size = write(&p, &run, compression, background, encoding);
        eprintln!(
            "push_slide, {name}: {size} bytes ({:.1} % of uncompressed)",
            100.0 * size as f64 / none as f64
        );
        group.bench_function(format!("push_slide_{name}"), |b| {
            b.iter(|| write(&p, &run, compression, background, encoding))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! Writing a trace: push_slide's run (23.9 s: 2 388 ticks of `/wmm/state` and `/tf`, its
//! events, the scene), recorded once, then written into memory as `wmm run --trace` writes it,
//! with each chunk compression. Target (issue 25): zstd at most a third of the uncompressed
//! size, its writing within 10 % of the uncompressed one's.
//!
//!     cargo bench -p wmm-runtime --bench trace

// The sizes are printed beside the times.
#![allow(clippy::print_stderr)]

use std::{io::Cursor, path::Path};

use criterion::{Criterion, criterion_group, criterion_main};
use wmm_runtime::{
    backend::sim::{Sim, SimConfig},
    files::project,
    trace::{
        Event, Sample, TraceError, TraceSink,
        mcap::{Compression, McapTrace},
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

fn write(p: &project::Project, run: &Keep, compression: Compression) -> usize {
    let mut out = Cursor::new(Vec::with_capacity(8 << 20));
    let mut t = McapTrace::compressed(&mut out, &Default::default(), compression)
        .and_then(|t| t.with_robot(&p.model, p.scene.as_ref()))
        .expect("a trace");
    let mut events = run.events.iter().peekable();
    for s in &run.samples {
        while let Some(e) = events.next_if(|e| e.t <= s.t) {
            t.event(e).expect("written");
        }
        t.sample(s).expect("written");
    }
    t.finish().expect("finished");
    out.into_inner().len()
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
    let none = write(&p, &run, Compression::None);
    let mut group = c.benchmark_group("trace");
    group.sample_size(20);
    for (name, compression) in [
        ("none", Compression::None),
        ("lz4", Compression::Lz4),
        ("zstd", Compression::Zstd),
    ] {
        let size = write(&p, &run, compression);
        eprintln!(
            "push_slide, {name}: {size} bytes ({:.1} % of uncompressed)",
            100.0 * size as f64 / none as f64
        );
        group.bench_function(format!("push_slide_{name}"), |b| {
            b.iter(|| write(&p, &run, compression))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

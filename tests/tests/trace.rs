//! The MCAP trace of a run, written to memory and read back with the mcap crate.

use std::io::Cursor;

use wmm_runtime::trace::{
    mcap::{Compression, EVENTS_TOPIC, McapTrace, STATE_TOPIC},
    metadata::Metadata,
};
use wmm_tests::{root, run};

#[test]
fn mcap_round_trip_in_memory() {
    let mut buf = Cursor::new(Vec::new());
    let meta = Metadata {
        mission: "hello".into(),
        ..Metadata::default()
    };
    let mut sink = McapTrace::new(&mut buf, &meta).expect("trace starts");
    let (_, summary) = run(&root().join("missions/hello.wmm"), &mut sink);
    sink.finish().expect("trace finishes");
    let bytes = buf.into_inner();

    let summary_section = mcap::Summary::read(&bytes)
        .expect("readable")
        .expect("has a summary");
    let topics: Vec<_> = summary_section
        .channels
        .values()
        .map(|c| c.topic.clone())
        .collect();
    assert!(
        topics.contains(&STATE_TOPIC.to_string()) && topics.contains(&EVENTS_TOPIC.to_string())
    );

    let mut states = Vec::new();
    let mut events = Vec::new();
    let mut logs = 0;
    for message in mcap::MessageStream::new(&bytes).expect("stream") {
        let message = message.expect("message decodes");
        let body: serde_json::Value = serde_json::from_slice(&message.data).expect("JSON");
        match message.channel.topic.as_str() {
            STATE_TOPIC => states.push(body),
            EVENTS_TOPIC => events.push(body),
            wmm_runtime::trace::mcap::LOG_TOPIC => logs += 1,
            other => panic!("unexpected topic {other}"),
        }
    }
    // One sample per tick, plus the final one.
    assert_eq!(states.len() as u64, summary.ticks + 1);
    assert_eq!(events.len(), summary.events.len());
    assert_eq!(logs, events.len());
    assert_eq!(events[0]["event"], "entered");
    assert_eq!(events[0]["state"], "reach");
    assert_eq!(events.last().expect("events")["outcome"], "success");
    let last = states.last().expect("samples");
    let xi: Vec<f64> = serde_json::from_value(last["xi"].clone()).expect("xi");
    assert_eq!(xi, summary.final_xi);
    assert_eq!(last["q"].as_array().expect("q").len(), 7);
    let metadata = mcap::read::LinearReader::new(&bytes)
        .expect("linear reader")
        .filter_map(|r| match r.expect("record") {
            mcap::records::Record::Metadata(m) => Some(m),
            _ => None,
        })
        .collect::<Vec<_>>();
    assert_eq!(metadata.len(), 1);
    assert_eq!(metadata[0].metadata["mission"], "hello");
}

#[test]
fn every_compression_reads_back_the_same_trace_and_zstd_is_a_fifth() {
    // push_slide with the robot's frames (`/tf` every tick): its chunks stored, lz4'd and
    // zstd'd; each read back by wmm's reader and by the mcap crate's to the same samples,
    // events and messages.
    let path = root().join("missions/push_slide.wmm");
    let l = wmm_tests::load(&path, &[]);
    let write = |compression: Compression| {
        let mut buf = Cursor::new(Vec::new());
        let mut sink = McapTrace::compressed(&mut buf, &Metadata::default(), compression)
            .and_then(|t| t.with_robot(&l.model, l.scene.as_ref()))
            .expect("trace starts");
        run(&path, &mut sink);
        sink.finish().expect("trace finishes");
        buf.into_inner()
    };
    let none = write(Compression::None);
    let plain = wmm_runtime::trace::read::read(&none).expect("reads");
    assert!(plain.samples.len() > 2000);
    let messages = |bytes: &[u8]| {
        mcap::MessageStream::new(bytes)
            .expect("stream")
            .map(|m| {
                let m = m.expect("message decodes");
                (m.channel.topic.clone(), m.log_time, m.data.into_owned())
            })
            .collect::<Vec<_>>()
    };
    let all = messages(&none);
    for (compression, at_most) in [(Compression::Lz4, 0.40), (Compression::Zstd, 0.25)] {
        let bytes = write(compression);
        let ratio = bytes.len() as f64 / none.len() as f64;
        assert!(ratio < at_most, "{compression:?}: {ratio:.3} of the size");
        let back = wmm_runtime::trace::read::read(&bytes).expect("reads");
        // (As text: a local run's link timings are NaN, which equals nothing.)
        let same =
            |a: &dyn std::fmt::Debug, b: &dyn std::fmt::Debug| format!("{a:?}") == format!("{b:?}");
        assert!(same(&back.samples, &plain.samples), "{compression:?}");
        assert!(same(&back.events, &plain.events), "{compression:?}");
        assert_eq!(back.counts, plain.counts, "{compression:?}");
        assert!(messages(&bytes) == all, "{compression:?}: other messages");
        // The chunks say how they are compressed.
        let chunk = mcap::read::LinearReader::new(&bytes)
            .expect("linear reader")
            .find_map(|r| match r.expect("record") {
                mcap::records::Record::Chunk { header, .. } => Some(header.compression),
                _ => None,
            });
        let name = match compression {
            Compression::Lz4 => "lz4",
            _ => "zstd",
        };
        assert_eq!(chunk.as_deref(), Some(name));
    }
    assert_eq!(Compression::parse("zstd"), Ok(Compression::Zstd));
    assert!(
        Compression::parse("gzip")
            .expect_err("no gzip")
            .contains("`lz4`")
    );
}

#[test]
fn events_are_logged_for_the_viewers_log_panels() {
    use wmm_runtime::trace::{
        Event, EventKind, RunOutcome, TraceSink,
        mcap::{LOG_TOPIC, LogLevel, log_level},
        timeline::event_line,
    };
    // hello's events, then a fault and its end: each event once more on `/wmm/log` as a
    // `foxglove.Log`, its line the timeline's, its level by kind.
    let mut buf = Cursor::new(Vec::new());
    let meta = Metadata {
        mission_file: "missions/hello.wmm".into(),
        ..Metadata::default()
    };
    let mut sink = McapTrace::new(&mut buf, &meta).expect("trace starts");
    let (_, summary) = run(&root().join("missions/hello.wmm"), &mut sink);
    let t = summary.t_end + 0.01;
    let fault = Event {
        t,
        kind: EventKind::Fault {
            reason: "late cycle".into(),
            task: "back".into(),
            stopped: true,
        },
    };
    let end = Event {
        t,
        kind: EventKind::Ended {
            outcome: RunOutcome::Fault,
            state: "back".into(),
        },
    };
    sink.event(&fault).expect("written");
    sink.event(&end).expect("written");
    sink.finish().expect("finished");
    let bytes = buf.into_inner();
    let mut events: Vec<Event> = summary.events.clone();
    events.extend([fault, end]);
    let logs: Vec<(u64, serde_json::Value)> = mcap::MessageStream::new(&bytes)
        .expect("stream")
        .filter_map(|m| {
            let m = m.expect("message");
            (m.channel.topic == LOG_TOPIC).then(|| {
                assert_eq!(
                    m.channel.schema.as_ref().map(|s| s.name.as_str()),
                    Some("foxglove.Log")
                );
                (m.log_time, serde_json::from_slice(&m.data).expect("JSON"))
            })
        })
        .collect();
    assert_eq!(logs.len(), events.len());
    for ((time, log), e) in logs.iter().zip(&events) {
        assert_eq!(log["message"], event_line(e).trim(), "{log}");
        assert_eq!(log["level"], log_level(e) as u8, "{log}");
        assert_eq!(log["file"], "missions/hello.wmm");
        let stamp = log["timestamp"]["sec"].as_u64().expect("sec") * 1_000_000_000
            + log["timestamp"]["nsec"].as_u64().expect("nsec");
        assert_eq!(stamp, *time);
    }
    let levels: Vec<u64> = logs
        .iter()
        .map(|(_, l)| l["level"].as_u64().expect("a level"))
        .collect();
    // A successful run is information; the fault and a run ended by it errors.
    assert!(
        levels[..levels.len() - 2]
            .iter()
            .all(|&l| l == LogLevel::Info as u64)
    );
    assert_eq!(levels[levels.len() - 2..], [4, 4]);
}

#[test]
fn joint_states_name_each_joint_with_its_position_velocity_and_effort() {
    // A kinematic mission on the unicycle (arm joints and wheel spins) and a torque one: each
    // tick's `/joint_states` against the sample's q, S(q) u and the actuators' torques.
    for mission in ["missions/push_slide.wmm", "missions/torque_reach.wmm"] {
        let path = root().join(mission);
        let l = wmm_tests::load(&path, &[]);
        let mut buf = Cursor::new(Vec::new());
        let mut sink = McapTrace::new(&mut buf, &Metadata::default())
            .and_then(|t| t.with_robot(&l.model, l.scene.as_ref()))
            .expect("trace starts");
        run(&path, &mut sink);
        sink.finish().expect("finished");
        let bytes = buf.into_inner();
        let trace = wmm_runtime::trace::read::read(&bytes).expect("reads");
        let states: Vec<serde_json::Value> = mcap::MessageStream::new(&bytes)
            .expect("stream")
            .filter_map(|m| {
                let m = m.expect("message");
                (m.channel.topic == "/joint_states")
                    .then(|| serde_json::from_slice(&m.data).expect("JSON"))
            })
            .collect();
        assert_eq!(states.len(), trace.samples.len(), "{mission}");
        let joints = l.model.joint_coordinates();
        let actuators = wmm_runtime::dynamics::actuators(&l.model);
        let torque = l.mission.control == wmm_lang::ir::Control::Torque;
        for (js, s) in states.iter().zip(&trace.samples) {
            let names: Vec<&str> = js["name"]
                .as_array()
                .expect("names")
                .iter()
                .map(|n| n.as_str().expect("a name"))
                .collect();
            assert_eq!(
                names,
                joints.iter().map(|(_, n)| n.as_str()).collect::<Vec<_>>()
            );
            let qdot = l.model.s(&s.q) * nalgebra::DVector::from_column_slice(&s.u);
            for (j, (k, name)) in joints.iter().enumerate() {
                assert_eq!(js["position"][j].as_f64(), Some(s.q[*k]), "{name}");
                let v = js["velocity"][j].as_f64().expect("a velocity");
                assert!((v - qdot[*k]).abs() < 1e-12, "{mission} {name}: {v}");
                if torque {
                    let e = js["effort"][j].as_f64().expect("an effort");
                    let want = actuators
                        .iter()
                        .position(|a| a.coord == *k)
                        .map_or(0.0, |a| s.torque[a]);
                    assert_eq!(e, want, "{mission} {name}");
                } else {
                    assert_eq!(js["effort"].as_array().map(Vec::len), Some(0));
                }
            }
        }
        // Something moved and something pushed.
        assert!(
            states
                .iter()
                .any(|js| js["velocity"][0].as_f64().unwrap_or(0.0).abs() > 1e-3)
        );
        if torque {
            assert!(
                states
                    .iter()
                    .any(|js| js["effort"][0].as_f64().unwrap_or(0.0).abs() > 1e-3)
            );
        }
    }
}

#[test]
fn the_same_mission_gives_a_byte_identical_trace() {
    let trace = || {
        let mut buf = Cursor::new(Vec::new());
        let meta = Metadata {
            mission: "hello".into(),
            ..Metadata::default()
        };
        let mut sink = McapTrace::new(&mut buf, &meta).expect("trace starts");
        run(&root().join("missions/hello.wmm"), &mut sink);
        sink.finish().expect("trace finishes");
        buf.into_inner()
    };
    let (a, b) = (trace(), trace());
    assert!(a.len() > 10_000);
    assert!(a == b, "two runs differ");
}

/// Raised by the sink below once enough samples went through, as Ctrl-C would.
static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// An MCAP sink that raises [`STOP`] after `after` samples.
struct Interrupting<'a, W: std::io::Write + std::io::Seek> {
    inner: McapTrace<W>,
    after: usize,
    seen: &'a mut usize,
}

impl<W: std::io::Write + std::io::Seek> wmm_runtime::trace::TraceSink for Interrupting<'_, W> {
    fn event(
        &mut self,
        e: &wmm_runtime::trace::Event,
    ) -> Result<(), wmm_runtime::trace::TraceError> {
        self.inner.event(e)
    }
    fn sample(
        &mut self,
        s: &wmm_runtime::trace::Sample,
    ) -> Result<(), wmm_runtime::trace::TraceError> {
        *self.seen += 1;
        if *self.seen == self.after {
            STOP.store(true, std::sync::atomic::Ordering::Relaxed);
        }
        self.inner.sample(s)
    }
}

#[test]
fn an_interrupted_run_leaves_a_readable_trace_with_every_sample() {
    let path = root().join("tests/cases/long_hold.wmm");
    let (_, compiled) = wmm_tests::compile(&path);
    let mission = compiled.mission.expect("lowered");
    let model = wmm_tests::robot_for(&path, &mission.robot);
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut seen = 0;
        let mut sink = Interrupting {
            inner: McapTrace::new(&mut buf, &Default::default()).expect("trace starts"),
            after: 300,
            seen: &mut seen,
        };
        let mut backend = wmm_runtime::backend::Kinematic::new(&model);
        let config = wmm_runtime::RunConfig {
            interrupt: Some(&STOP),
            ..wmm_runtime::RunConfig::default()
        };
        let summary = wmm_runtime::run(&mission, &model, &mut backend, &mut sink, &config)
            .expect("the run ends");
        assert_eq!(summary.outcome, wmm_runtime::trace::RunOutcome::Interrupted);
        let Interrupting { inner, .. } = sink;
        inner.finish().expect("trace finishes");
    }
    let bytes = buf.into_inner();
    let mut times = Vec::new();
    let mut last_event = None;
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("readable to the end");
        let v: serde_json::Value = serde_json::from_slice(&m.data).expect("json");
        if m.channel.topic == STATE_TOPIC {
            times.push(v["t"].as_f64().expect("t"));
        } else if m.channel.topic == EVENTS_TOPIC {
            last_event = Some(v);
        }
    }
    // Every tick up to the interruption (the one that saw it included), none missing.
    assert_eq!(times.len(), 301);
    for (k, t) in times.iter().enumerate() {
        assert!((t - k as f64 * 0.01).abs() < 1e-9);
    }
    let last = last_event.expect("events");
    assert_eq!(last["event"], "ended");
    assert_eq!(last["outcome"], "interrupted");
}

#[test]
fn the_trace_carries_foxglove_frame_transforms_and_a_3d_scene() {
    let path = root().join("missions/push_slide.wmm");
    let (_, compiled) = wmm_tests::compile(&path);
    let mission = compiled.mission.expect("lowered");
    let model = wmm_tests::robot_for(&path, &mission.robot);
    let scene = wmm_tests::scene_for(&path, &mission);
    let mut buf = Cursor::new(Vec::new());
    {
        let mut sink = McapTrace::new(&mut buf, &Default::default())
            .and_then(|t| t.with_robot(&model, scene.as_ref()))
            .expect("trace starts");
        run(&path, &mut sink);
        sink.finish().expect("trace finishes");
    }
    let bytes = buf.into_inner();
    let summary = mcap::Summary::read(&bytes)
        .expect("readable")
        .expect("a summary");
    let schema = |topic: &str| {
        summary
            .channels
            .values()
            .find(|c| c.topic == topic)
            .and_then(|c| {
                c.schema
                    .as_ref()
                    .map(|s| (s.name.clone(), s.encoding.clone()))
            })
    };
    assert_eq!(
        schema("/tf"),
        Some(("foxglove.FrameTransforms".into(), "jsonschema".into()))
    );
    assert_eq!(
        schema("/scene"),
        Some(("foxglove.SceneUpdate".into(), "jsonschema".into()))
    );
    let (mut tf, mut statics, mut states, mut scenes) = (Vec::new(), None, Vec::new(), 0);
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("message");
        let v: serde_json::Value = serde_json::from_slice(&m.data).expect("json");
        match m.channel.topic.as_str() {
            "/tf" => tf.push(v),
            "/tf_static" => statics = Some(v),
            STATE_TOPIC => states.push(v),
            "/scene" => scenes += 1,
            _ => {}
        }
    }
    assert_eq!(tf.len(), states.len(), "a transform message per tick");
    assert_eq!(
        scenes, 1,
        "the scene and the robot in one message: /tf animates them"
    );
    // The tool's frame, through the tree from `odom`, is where the state says the
    // end-effector is.
    let statics = statics.expect("the fixed joints on /tf_static");
    let last_tf = tf.last().expect("transforms");
    let all: Vec<&serde_json::Value> = statics["transforms"]
        .as_array()
        .into_iter()
        .chain(last_tf["transforms"].as_array())
        .flatten()
        .collect();
    let n = |v: &serde_json::Value, k: &str| v[k].as_f64().expect("a number");
    let mut at = "tool".to_string();
    let mut pose = nalgebra::Isometry3::identity();
    while at != "odom" {
        let t = all
            .iter()
            .find(|t| t["child_frame_id"] == at.as_str())
            .unwrap_or_else(|| panic!("no transform to `{at}`"));
        let (p, r) = (&t["translation"], &t["rotation"]);
        let step = nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(n(p, "x"), n(p, "y"), n(p, "z")),
            nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
                n(r, "w"),
                n(r, "x"),
                n(r, "y"),
                n(r, "z"),
            )),
        );
        pose = step * pose;
        at = t["parent_frame_id"].as_str().expect("a parent").to_string();
    }
    let xi = &states.last().expect("states")["xi"];
    for (axis, k) in [("x", 0), ("y", 1)] {
        let a = pose.translation.vector[k];
        let b = xi[k].as_f64().expect("number");
        assert!((a - b).abs() < 1e-9, "{axis}: {a} vs {b}");
    }
}

#[test]
fn values_json_cannot_hold_are_read_back() {
    // A constraint released to none has no indicator (NaN), and an unmeasured indicator is
    // infinite: both are written as `null`.
    let e = wmm_runtime::trace::Event {
        t: 1.0,
        kind: wmm_runtime::trace::EventKind::Constraint {
            from: Some("avoid".into()),
            to: None,
            indicator: f64::NAN,
            blend_s: 0.3,
            task: "reach".into(),
            measure: String::new(),
            always: false,
        },
    };
    let text = serde_json::to_string(&e).expect("json");
    assert!(text.contains("\"indicator\":null"));
    let back: wmm_runtime::trace::Event = serde_json::from_str(&text).expect("read back");
    let wmm_runtime::trace::EventKind::Constraint { indicator, .. } = back.kind else {
        panic!("a constraint event")
    };
    assert!(indicator.is_nan());
    let s = wmm_runtime::trace::Sample {
        indicators: vec![0.5, f64::INFINITY],
        ..Default::default()
    };
    let back: wmm_runtime::trace::Sample =
        serde_json::from_str(&serde_json::to_string(&s).expect("json")).expect("read back");
    assert_eq!(back.indicators[0], 0.5);
    assert!(back.indicators[1].is_nan());
}

/// The runtime's reader gives back what the run recorded: the metadata as written, every
/// sample and event, the scene's obstacles; a trace cut short is read up to the break.
#[test]
fn the_reader_gives_back_what_was_recorded() {
    let path = root().join("missions/avoid_obstacle.wmm");
    let mut buf = Cursor::new(Vec::new());
    let meta = Metadata {
        mission: "avoid".into(),
        platform_index: Some(2),
        constraints: vec!["a".into(), "b".into()],
        seed: Some(3),
        ..Metadata::default()
    };
    let (l, rec) = {
        let mut rec = wmm_tests::Recorder::default();
        let (mission, _) = run(&path, &mut rec);
        (mission, rec)
    };
    let model = wmm_tests::robot_for(&path, &l.robot);
    let scene = wmm_tests::scene_for(&path, &l);
    let mut sink = McapTrace::new(&mut buf, &meta)
        .and_then(|t| t.with_robot(&model, scene.as_ref()))
        .expect("trace starts");
    let (_, summary) = run(&path, &mut sink);
    sink.finish().expect("trace finishes");
    let bytes = buf.into_inner();
    let back = wmm_runtime::trace::read::read(&bytes).expect("a trace");
    assert_eq!(back.metadata, meta);
    // As JSON: a NaN (no measure) reads back as NaN, which is equal to nothing.
    let json = |s: &[wmm_runtime::trace::Sample]| serde_json::to_string(s).expect("JSON");
    assert_eq!(json(&back.samples), json(&rec.samples));
    assert_eq!(back.events, rec.events);
    assert_eq!(back.events.len(), summary.events.len());
    let obstacles = scene.map_or(0, |s| s.obstacles.len());
    assert!(obstacles > 0 && back.obstacles.len() == obstacles);
    assert!(back.truncated.is_none());
    // Cut short: what is before the break is read, and the break is said.
    let cut = wmm_runtime::trace::read::read(&bytes[..bytes.len() / 2]).expect("readable part");
    assert!(cut.truncated.is_some());
    assert!(!cut.samples.is_empty() && cut.samples.len() < back.samples.len());
    assert_eq!(json(&cut.samples), json(&back.samples[..cut.samples.len()]));
    // Not a trace at all.
    assert!(wmm_runtime::trace::read::read(b"not an mcap file").is_err());
}

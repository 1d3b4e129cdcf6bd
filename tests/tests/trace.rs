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

/// A mission's trace in memory with the robot's channels, as `wmm run` writes it (its
/// constraints' names in the metadata).
fn trace_with_robot(mission: &str) -> Vec<u8> {
    let path = root().join(mission);
    let l = wmm_tests::load(&path, &[]);
    let meta = Metadata {
        constraints: l
            .mission
            .constraints
            .iter()
            .map(|c| c.name.clone())
            .collect(),
        ..Metadata::default()
    };
    let mut buf = Cursor::new(Vec::new());
    {
        let mut sink = McapTrace::new(&mut buf, &meta)
            .and_then(|t| t.with_robot(&l.model, l.scene.as_ref()))
            .expect("trace starts");
        run(&path, &mut sink);
        sink.finish().expect("trace finishes");
    }
    buf.into_inner()
}

/// A mission's `/wmm/plot` and `/wmm/state` messages, written with its constraints' names.
fn plot_and_states(
    mission: &str,
) -> (
    serde_json::Value,
    Vec<(serde_json::Value, serde_json::Value)>,
) {
    let bytes = trace_with_robot(mission);
    let summary = mcap::Summary::read(&bytes)
        .expect("readable")
        .expect("a summary");
    let schema = summary
        .channels
        .values()
        .find(|c| c.topic == "/wmm/plot")
        .and_then(|c| c.schema.as_ref())
        .map(|s| serde_json::from_slice(&s.data).expect("a JSON schema"))
        .expect("a /wmm/plot channel");
    let (mut plots, mut states) = (Vec::new(), Vec::new());
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("message");
        let v: serde_json::Value = serde_json::from_slice(&m.data).expect("JSON");
        match m.channel.topic.as_str() {
            "/wmm/plot" => plots.push(v),
            STATE_TOPIC => states.push(v),
            _ => {}
        }
    }
    assert_eq!(plots.len(), states.len(), "{mission}: a /wmm/plot per tick");
    (schema, plots.into_iter().zip(states).collect())
}

#[test]
fn plots_pick_each_number_by_name() {
    let same =
        |a: &serde_json::Value, b: &serde_json::Value, what: &str| match (a.as_f64(), b.as_f64()) {
            (Some(x), Some(y)) => {
                assert!((x - y).abs() <= 1e-12 * y.abs().max(1.0), "{what}: {x} {y}")
            }
            _ => assert!(a.is_null() && b.is_null(), "{what}: {a} {b}"),
        };
    // Two constraints switching with a blend, on the kinematic robot.
    let (schema, ticks) = plot_and_states("missions/avoid_obstacle.wmm");
    let named: Vec<&str> = schema["properties"]["constraints"]["properties"]
        .as_object()
        .expect("the constraints by name")
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(named, ["avoid", "dexterity"]);
    let (mut blending, mut between_two) = (0, 0);
    for (plot, state) in &ticks {
        for (k, c) in ["avoid", "dexterity"].into_iter().enumerate() {
            same(
                &plot["constraints"][c]["indicator"],
                &state["indicators"][k],
                c,
            );
            let active = state["constraint"] == c;
            assert_eq!(plot["constraints"][c]["active"], u8::from(active), "{c}");
        }
        for (k, axis) in ["x", "y"].into_iter().enumerate() {
            same(&plot["set_point"][axis], &state["xi_ref"][k], "set-point");
            same(&plot["tool"][axis], &state["xi"][k], "tool");
            same(&plot["error"][axis], &state["error"][k], "error");
        }
        same(
            &plot["set_point_rate"]["vx"],
            &state["xi_dot_ref"][0],
            "rate",
        );
        same(&plot["alpha_s"], &state["alpha"], "alpha_s");
        same(&plot["time_scale"], &state["time_scale"], "time scale");
        same(&plot["blend"], &state["blend"], "blend");
        // The weights of the blend: β to the active constraint, 1 − β to the one it replaces
        // (none when the switch is from no constraint).
        let beta = |c: &str| plot["constraints"][c]["beta"].as_f64().expect("a weight");
        let total = beta("avoid") + beta("dexterity");
        let blend = state["blend"].as_f64().expect("blend");
        let active = state["constraint"].as_str().expect("a name");
        if blend < 1.0 {
            blending += 1;
            if !active.is_empty() {
                assert!((beta(active) - blend).abs() < 1e-12, "{plot}");
            }
            if (total - 1.0).abs() < 1e-12 && active.is_empty() || total > blend + 1e-12 {
                between_two += 1;
                assert!((total - 1.0).abs() < 1e-12, "{plot}");
            }
        } else if !active.is_empty() {
            assert_eq!((beta(active), total), (1.0, 1.0), "{plot}");
        } else {
            assert_eq!(total, 0.0, "{plot}");
        }
    }
    assert!(
        blending > 0 && between_two > 0,
        "{blending} blending ticks, {between_two} between two"
    );
    // Under torque control, the torques by actuator.
    let (schema, ticks) = plot_and_states("missions/torque_reach.wmm");
    let names: Vec<String> = schema["properties"]["torque"]["properties"]
        .as_object()
        .expect("the actuators by name")
        .keys()
        .cloned()
        .collect();
    assert!(names.len() >= 4, "{names:?}");
    let model = wmm_tests::load(&root().join("missions/torque_reach.wmm"), &[]).model;
    let actuators = wmm_runtime::dynamics::actuators(&model);
    for (plot, state) in ticks.iter().step_by(50) {
        for (k, a) in actuators.iter().enumerate() {
            same(&plot["torque"][&a.name], &state["torque"][k], &a.name);
        }
        let f = &state["force"];
        let norm = (0..3)
            .map(|k| f[k].as_f64().expect("N").powi(2))
            .sum::<f64>()
            .sqrt();
        same(&plot["force"]["norm"], &serde_json::json!(norm), "force");
    }
}

#[test]
fn the_shipped_foxglove_layout_names_only_what_a_trace_has() {
    let layout: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("docs/foxglove-layout.json")).expect("the layout"),
    )
    .expect("JSON");
    let bytes = trace_with_robot("missions/avoid_obstacle.wmm");
    // A message of each topic, the last one.
    let mut last: std::collections::BTreeMap<String, serde_json::Value> = Default::default();
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("message");
        last.insert(
            m.channel.topic.clone(),
            serde_json::from_slice(&m.data).expect("JSON"),
        );
    }
    let mut paths = Vec::new();
    for panel in layout["configById"].as_object().expect("panels").values() {
        for p in panel["paths"].as_array().into_iter().flatten() {
            paths.push(p["value"].as_str().expect("a path").to_string());
        }
        for topic in panel["topics"]
            .as_object()
            .into_iter()
            .flat_map(|t| t.keys())
        {
            assert!(
                last.contains_key(topic),
                "the layout shows `{topic}`: no such topic"
            );
        }
        if let Some(t) = panel["topicToRender"].as_str() {
            assert!(
                last.contains_key(t),
                "the log panel renders `{t}`: no such topic"
            );
        }
    }
    assert!(paths.len() >= 10, "{paths:?}");
    for p in &paths {
        let (topic, fields) = p.split_once('.').expect("/topic.field");
        let mut v = last
            .get(topic)
            .unwrap_or_else(|| panic!("`{p}`: no topic `{topic}`"));
        for f in fields.split('.') {
            let (name, index) = match f.split_once('[') {
                Some((n, i)) => (n, i.trim_end_matches(']').parse::<usize>().ok()),
                None => (f, None),
            };
            v = v
                .get(name)
                .unwrap_or_else(|| panic!("`{p}`: no field `{name}`"));
            if let Some(k) = index {
                v = v.get(k).unwrap_or_else(|| panic!("`{p}`: no element {k}"));
            }
        }
        assert!(v.is_number() || v.is_string() || v.is_null(), "`{p}`: {v}");
    }
}

#[test]
fn a_protobuf_trace_carries_the_same_transforms_logs_urdf_and_joint_states() {
    use foxglove::Decode;
    use wmm_runtime::trace::wire::Encoding;
    let path = root().join("missions/gripper_reach.wmm");
    let l = wmm_tests::load(&path, &[]);
    let write = |encoding| {
        let mut buf = Cursor::new(Vec::new());
        let mut sink =
            McapTrace::encoded(&mut buf, &Metadata::default(), Compression::Zstd, encoding)
                .and_then(|t| t.with_robot(&l.model, l.scene.as_ref()))
                .expect("trace starts");
        run(&path, &mut sink);
        sink.finish().expect("trace finishes");
        buf.into_inner()
    };
    let (json, pb) = (write(Encoding::Json), write(Encoding::Protobuf));
    // `wmm trace` and `wmm plot` read both alike: the states, the scene's obstacles, boards
    // and footprint.
    let (a, b) = (
        wmm_runtime::trace::read::read(&json).expect("the JSON trace reads"),
        wmm_runtime::trace::read::read(&pb).expect("the Protobuf trace reads"),
    );
    assert_eq!(a.samples.len(), b.samples.len());
    // The states alike, number for number (compared as JSON: NaN for NaN); `/wmm/state` and
    // `/wmm/plot` in Protobuf with wmm's own schemas, a message per tick on each.
    let json_of = |s: &[wmm_runtime::trace::Sample]| serde_json::to_value(s).expect("JSON");
    assert_eq!(json_of(&a.samples), json_of(&b.samples));
    for topic in ["/wmm/state", "/wmm/plot"] {
        assert_eq!(b.counts.get(topic), Some(&b.samples.len()), "{topic}");
    }
    assert_eq!((a.obstacles, a.boards), (b.obstacles, b.boards));
    assert!(a.footprint.is_some() && a.footprint == b.footprint);
    let messages = |bytes: &[u8], topic: &str| -> Vec<(String, String, Vec<u8>)> {
        mcap::MessageStream::new(bytes)
            .expect("stream")
            .map(|m| m.expect("message"))
            .filter(|m| m.channel.topic == topic)
            .map(|m| {
                let schema = m.channel.schema.as_ref().expect("a schema");
                (
                    schema.encoding.clone(),
                    m.channel.message_encoding.clone(),
                    m.data.into_owned(),
                )
            })
            .collect()
    };
    for topic in ["/wmm/state", "/wmm/plot"] {
        let b = messages(&pb, topic);
        assert!(!b.is_empty() && b.iter().all(|(s, m, _)| s == "protobuf" && m == "protobuf"));
    }
    // /tf and /tf_static: Foxglove's Protobuf schema, the same frames and numbers.
    for topic in ["/tf", "/tf_static"] {
        let (a, b) = (messages(&json, topic), messages(&pb, topic));
        assert_eq!(a.len(), b.len(), "{topic}");
        assert!(b.iter().all(|(s, m, _)| s == "protobuf" && m == "protobuf"));
        for ((_, _, ja), (_, _, pa)) in a.iter().zip(&b) {
            let j: serde_json::Value = serde_json::from_slice(ja).expect("JSON");
            let p = foxglove::messages::FrameTransforms::decode(pa.as_slice()).expect("protobuf");
            let jt = j["transforms"].as_array().expect("transforms");
            assert_eq!(jt.len(), p.transforms.len());
            for (jt, pt) in jt.iter().zip(&p.transforms) {
                assert_eq!(jt["child_frame_id"], pt.child_frame_id.as_str());
                assert_eq!(jt["parent_frame_id"], pt.parent_frame_id.as_str());
                let t = pt.translation.expect("a translation");
                let r = pt.rotation.expect("a rotation");
                for (k, x) in [("x", t.x), ("y", t.y), ("z", t.z)] {
                    assert_eq!(jt["translation"][k].as_f64(), Some(x));
                }
                assert_eq!(jt["rotation"]["w"].as_f64(), Some(r.w));
            }
        }
    }
    // The log: the same lines and levels.
    let (a, b) = (messages(&json, "/wmm/log"), messages(&pb, "/wmm/log"));
    assert_eq!(a.len(), b.len());
    for ((_, _, ja), (_, _, pa)) in a.iter().zip(&b) {
        let j: serde_json::Value = serde_json::from_slice(ja).expect("JSON");
        let p = foxglove::messages::Log::decode(pa.as_slice()).expect("protobuf");
        assert_eq!(j["message"], p.message.as_str());
        assert_eq!(j["level"].as_i64(), Some(i64::from(p.level)));
    }
    // The scene: Foxglove's SceneUpdate with the same entities.
    let (a, b) = (messages(&json, "/scene"), messages(&pb, "/scene"));
    let j: serde_json::Value = serde_json::from_slice(&a[0].2).expect("JSON");
    let p = foxglove::messages::SceneUpdate::decode(b[0].2.as_slice()).expect("protobuf");
    assert_eq!(
        j["entities"].as_array().map(Vec::len),
        Some(p.entities.len())
    );
    assert!(p.entities.iter().any(|e| !e.lines.is_empty()));
    // The ROS messages in CDR: the URDF's text, the joint states.
    let (a, b) = (
        messages(&json, "/robot_description"),
        messages(&pb, "/robot_description"),
    );
    assert_eq!((b[0].0.as_str(), b[0].1.as_str()), ("ros2msg", "cdr"));
    let j: serde_json::Value = serde_json::from_slice(&a[0].2).expect("JSON");
    #[derive(serde::Deserialize)]
    struct Text {
        data: String,
    }
    let text: Text = wmm_runtime::backend::ros2::msg::decode(&b[0].2).expect("CDR");
    assert_eq!(j["data"], text.data.as_str());
    let (a, b) = (
        messages(&json, "/joint_states"),
        messages(&pb, "/joint_states"),
    );
    assert_eq!(a.len(), b.len());
    for ((_, _, ja), (_, _, pa)) in a.iter().zip(&b).step_by(37) {
        let j: serde_json::Value = serde_json::from_slice(ja).expect("JSON");
        let p: wmm_runtime::backend::ros2::msg::JointState =
            wmm_runtime::backend::ros2::msg::decode(pa).expect("CDR");
        assert_eq!(j["name"].as_array().map(Vec::len), Some(p.name.len()));
        for (k, x) in p.position.iter().enumerate() {
            assert_eq!(j["position"][k].as_f64(), Some(*x));
        }
        assert_eq!(
            j["header"]["stamp"]["nsec"].as_u64(),
            Some(u64::from(p.header.stamp.nanosec))
        );
    }
}

/// A file in memory that a writing thread can own: the bytes stay readable here. It fails
/// every write past `fail_after` bytes, as a full disk would.
#[derive(Clone)]
struct Shared {
    bytes: std::sync::Arc<std::sync::Mutex<Cursor<Vec<u8>>>>,
    fail_after: usize,
}

impl Shared {
    fn new(fail_after: usize) -> Self {
        Shared {
            bytes: Default::default(),
            fail_after,
        }
    }

    fn take(&self) -> Vec<u8> {
        self.bytes.lock().expect("not poisoned").get_ref().clone()
    }
}

impl std::io::Write for Shared {
    fn write(&mut self, data: &[u8]) -> std::io::Result<usize> {
        let mut c = self.bytes.lock().expect("not poisoned");
        if c.position() as usize + data.len() > self.fail_after {
            return Err(std::io::Error::other("no space left on the device"));
        }
        c.write(data)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl std::io::Seek for Shared {
    fn seek(&mut self, to: std::io::SeekFrom) -> std::io::Result<u64> {
        self.bytes.lock().expect("not poisoned").seek(to)
    }
}

/// A run's trace written on a thread of its own, as `wmm run` writes it.
fn in_background(path: &str, out: Shared, finish: bool) -> Result<(), String> {
    let path = root().join(path);
    let l = wmm_tests::load(&path, &[]);
    let mut sink = McapTrace::new(out, &Metadata::default())
        .and_then(|t| t.with_robot(&l.model, l.scene.as_ref()))
        .map_err(|e| e.to_string())?
        .in_background();
    let config = wmm_runtime::backend::sim::SimConfig::for_mission(&l.model, &l.mission);
    let mut sim = wmm_runtime::backend::sim::Sim::new(&l.model, l.scene.as_ref(), config);
    let run = wmm_runtime::run_in(
        &l.mission,
        &l.model,
        &wmm_runtime::World {
            scene: l.scene.as_ref(),
            inputs: &l.inputs,
        },
        &mut sim,
        &mut sink,
        &wmm_runtime::RunConfig::default(),
    );
    if !finish {
        // Dropped unfinished: the thread still finishes the file.
        drop(sink);
        return Ok(());
    }
    run.map_err(|e| e.to_string())?;
    sink.finish().map_err(|e| e.to_string())
}

#[test]
fn a_trace_written_in_the_background_is_the_same_bytes_and_its_failures_are_reported() {
    let path = "missions/push_slide.wmm";
    let here = {
        let l = wmm_tests::load(&root().join(path), &[]);
        let mut buf = Cursor::new(Vec::new());
        let mut sink = McapTrace::new(&mut buf, &Metadata::default())
            .and_then(|t| t.with_robot(&l.model, l.scene.as_ref()))
            .expect("trace starts");
        wmm_tests::run_sim(&root().join(path), &mut sink, |c| c);
        sink.finish().expect("finishes");
        buf.into_inner()
    };
    assert!(here.len() > 500_000, "{}", here.len());
    let out = Shared::new(usize::MAX);
    in_background(path, out.clone(), true).expect("written");
    assert!(out.take() == here, "the thread wrote other bytes");
    // Dropped before its end: a complete file all the same.
    let out = Shared::new(usize::MAX);
    in_background(path, out.clone(), false).expect("dropped");
    assert!(out.take() == here);
    // A disk that fills up: the run or the finish says so, nothing panics.
    for fail_after in [1_000, 200_000, here.len() - 100] {
        let e = in_background(path, Shared::new(fail_after), true)
            .expect_err("a full disk is an error");
        assert!(e.contains("no space left"), "{fail_after}: {e}");
    }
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
    // The margins: absent unless measured (not even a key), a NaN one read back as absent.
    let text = serde_json::to_string(&s).expect("json");
    assert!(
        !text.contains("tip_margin_m") && !text.contains("slip_margin"),
        "{text}"
    );
    let m = wmm_runtime::trace::Sample {
        tip_margin_m: Some(0.12),
        slip_margin: Some(f64::NAN),
        ..Default::default()
    };
    let back: wmm_runtime::trace::Sample =
        serde_json::from_str(&serde_json::to_string(&m).expect("json")).expect("read back");
    assert_eq!((back.tip_margin_m, back.slip_margin), (Some(0.12), None));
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

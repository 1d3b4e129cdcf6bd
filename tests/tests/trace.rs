//! The MCAP trace of a run, written to memory and read back with the mcap crate.

use std::{collections::BTreeMap, io::Cursor};

use wmm_runtime::trace::mcap::{EVENTS_TOPIC, McapTrace, STATE_TOPIC};
use wmm_tests::{root, run};

#[test]
fn mcap_round_trip_in_memory() {
    let mut buf = Cursor::new(Vec::new());
    let meta = BTreeMap::from([("mission".to_string(), "hello".to_string())]);
    let mut sink = McapTrace::new(&mut buf, meta).expect("trace starts");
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
    for message in mcap::MessageStream::new(&bytes).expect("stream") {
        let message = message.expect("message decodes");
        let body: serde_json::Value = serde_json::from_slice(&message.data).expect("JSON");
        match message.channel.topic.as_str() {
            STATE_TOPIC => states.push(body),
            EVENTS_TOPIC => events.push(body),
            other => panic!("unexpected topic {other}"),
        }
    }
    // One sample per tick, plus the final one.
    assert_eq!(states.len() as u64, summary.ticks + 1);
    assert_eq!(events.len(), summary.events.len());
    assert_eq!(events[0]["event"], "entered");
    assert_eq!(events[0]["state"], "reach");
    assert_eq!(events.last().expect("events")["outcome"], "success");
    let last = states.last().expect("samples");
    let xi: Vec<f64> = serde_json::from_value(last["xi"].clone()).expect("xi");
    assert_eq!(xi, summary.final_xi.to_vec());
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
fn the_same_mission_gives_a_byte_identical_trace() {
    let trace = || {
        let mut buf = Cursor::new(Vec::new());
        let meta = BTreeMap::from([("mission".to_string(), "hello".to_string())]);
        let mut sink = McapTrace::new(&mut buf, meta).expect("trace starts");
        run(&root().join("missions/hello.wmm"), &mut sink);
        sink.finish().expect("trace finishes");
        buf.into_inner()
    };
    let (a, b) = (trace(), trace());
    assert!(a.len() > 10_000);
    assert!(a == b, "two runs differ");
}

//! The trace's metadata: what was run, on what, how. One type, written into the MCAP file's
//! `wmm.mission` metadata record and read back from it by the same code ([`Metadata::to_map`],
//! [`Metadata::from_map`]), so that no key is spelled twice.
//!
//! An MCAP metadata record is a map of strings: numbers are written as decimal text, lists
//! comma-separated. A key the reader does not know is ignored; a missing one reads as its
//! default (an older or foreign trace).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// The name of the metadata record wmm writes.
pub const RECORD: &str = "wmm.mission";

/// What a trace records about its run.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Metadata {
    /// The mission's name, its file (as given) and its source text.
    pub mission: String,
    pub mission_file: String,
    pub mission_source: String,
    /// The robot's name and file.
    pub robot: String,
    pub robot_file: String,
    /// Index of the platform's x in the configuration (y and ϑ follow).
    #[serde(with = "text", skip_serializing_if = "Option::is_none")]
    pub platform_index: Option<usize>,
    /// The mission's constraints, in its order (the order of each sample's indicators).
    #[serde(with = "comma_list")]
    pub constraints: Vec<String>,
    /// The scene file ("" without a scene).
    pub scene_file: String,
    pub backend: String,
    /// The simulator's seed.
    #[serde(with = "text", skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    pub wmm_version: String,
    /// The mission's parameters as `name=value`, comma-separated (`(--set)` after overrides).
    pub parameters: String,
    /// The run's start on the wall clock, ns since the Unix epoch: each message's log time is
    /// it plus the mission time, so that a viewer shows the day the run was made (None: log
    /// times are the mission time, as in traces before it).
    #[serde(with = "text", skip_serializing_if = "Option::is_none")]
    pub start_unix_ns: Option<u64>,
}

/// The name of the metadata record of how the run went, written as the trace is finished
/// ([`RunRecord`]).
pub const RUN_RECORD: &str = "wmm.run";

/// How long a run took: its mission time and its wall-clock time (the whole run: the
/// controller, the backend, the trace). Written as the `wmm.run` metadata record when the run
/// ended with a result.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunRecord {
    /// Mission time at the end, s.
    pub mission_s: f64,
    /// Wall-clock time of the run, s.
    pub wall_s: f64,
}

impl RunRecord {
    /// Mission time over wall time: how many times faster than real time the run went.
    pub fn real_time_factor(&self) -> f64 {
        self.mission_s / self.wall_s
    }

    /// As the MCAP record's map of strings (seconds to the microsecond, the factor to three
    /// significant digits).
    pub fn to_map(&self) -> BTreeMap<String, String> {
        BTreeMap::from([
            ("mission_s".to_string(), format!("{:.6}", self.mission_s)),
            ("wall_s".to_string(), format!("{:.6}", self.wall_s)),
            (
                "real_time_factor".to_string(),
                format!("{:.3}", self.real_time_factor()),
            ),
        ])
    }

    /// From the MCAP record's map of strings; `None` if a time is missing or not a number
    /// (a foreign record of the same name).
    pub fn from_map(map: &BTreeMap<String, String>) -> Option<RunRecord> {
        let number = |key: &str| map.get(key)?.parse::<f64>().ok().filter(|v| v.is_finite());
        Some(RunRecord {
            mission_s: number("mission_s")?,
            wall_s: number("wall_s")?,
        })
    }
}

/// The line `wmm run` and `wmm trace summary` print of a [`RunRecord`]: `real time: 9.740 s
/// in 0.120 s, 81× real time`.
pub fn real_time_line(run: &RunRecord) -> String {
    format!(
        "real time: {:.3} s in {:.3} s, {:.0}× real time",
        run.mission_s,
        run.wall_s,
        run.real_time_factor()
    )
}

/// Why a metadata record cannot be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetadataError(pub String);

impl std::fmt::Display for MetadataError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the trace's metadata: {}", self.0)
    }
}

impl std::error::Error for MetadataError {}

impl Metadata {
    /// As the MCAP record's map of strings.
    pub fn to_map(&self) -> BTreeMap<String, String> {
        let serde_json::Value::Object(fields) =
            serde_json::to_value(self).expect("metadata serialises to a JSON object")
        else {
            unreachable!("a struct serialises to a JSON object")
        };
        fields
            .into_iter()
            .map(|(k, v)| match v {
                serde_json::Value::String(s) => (k, s),
                // Every field is written as text (see the field attributes).
                other => (k, other.to_string()),
            })
            .collect()
    }

    /// From the MCAP record's map of strings.
    pub fn from_map(map: &BTreeMap<String, String>) -> Result<Metadata, MetadataError> {
        let object = map
            .iter()
            .map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone())))
            .collect();
        serde_json::from_value(serde_json::Value::Object(object))
            .map_err(|e| MetadataError(e.to_string()))
    }
}

/// A number written as decimal text.
mod text {
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub fn serialize<T: ToString, S: Serializer>(v: &Option<T>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(v) => s.serialize_str(&v.to_string()),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, T, D>(d: D) -> Result<Option<T>, D::Error>
    where
        T: std::str::FromStr,
        T::Err: std::fmt::Display,
        D: Deserializer<'de>,
    {
        let s = String::deserialize(d)?;
        if s.is_empty() {
            return Ok(None);
        }
        s.parse()
            .map(Some)
            .map_err(|e| D::Error::custom(format!("`{s}` is not a number: {e}")))
    }
}

/// A list written comma-separated ("" for none).
mod comma_list {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &[String], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&v.join(","))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<String>, D::Error> {
        let s = String::deserialize(d)?;
        Ok(if s.is_empty() {
            Vec::new()
        } else {
            s.split(',').map(String::from).collect()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> Metadata {
        Metadata {
            mission: "hello".into(),
            mission_file: "missions/hello.wmm".into(),
            mission_source: "mission \"hello\" { ... }".into(),
            robot: "unicycle_2r".into(),
            robot_file: "examples/robots/unicycle_2r.ron".into(),
            platform_index: Some(2),
            constraints: vec!["avoid".into(), "dexterity".into()],
            scene_file: String::new(),
            backend: "sim".into(),
            seed: Some(7),
            wmm_version: "0.1.0".into(),
            parameters: "speed=0.2 m/s".into(),
            start_unix_ns: Some(1_766_361_600_123_456_789),
        }
    }

    #[test]
    fn written_as_a_map_of_text_and_read_back() {
        let m = example();
        let map = m.to_map();
        assert_eq!(map["platform_index"], "2");
        assert_eq!(map["seed"], "7");
        assert_eq!(map["constraints"], "avoid,dexterity");
        assert_eq!(map["scene_file"], "");
        assert_eq!(map["start_unix_ns"], "1766361600123456789");
        assert_eq!(map.len(), 13, "{map:?}");
        assert_eq!(Metadata::from_map(&map), Ok(m));
    }

    #[test]
    fn missing_keys_read_as_defaults_and_unknown_ones_are_ignored() {
        let map = BTreeMap::from([
            ("mission".to_string(), "m".to_string()),
            ("from_a_later_version".to_string(), "x".to_string()),
        ]);
        let m = Metadata::from_map(&map).expect("readable");
        assert_eq!(m.mission, "m");
        assert_eq!((m.seed, m.platform_index), (None, None));
        assert!(m.constraints.is_empty());
    }

    #[test]
    fn the_run_record_is_read_back_and_a_foreign_one_is_ignored() {
        let run = RunRecord {
            mission_s: 9.74,
            wall_s: 0.125,
        };
        let map = run.to_map();
        assert_eq!(map["real_time_factor"], "77.920");
        assert_eq!(RunRecord::from_map(&map), Some(run));
        assert_eq!(
            real_time_line(&run),
            "real time: 9.740 s in 0.125 s, 78× real time"
        );
        let foreign = BTreeMap::from([("wall_s".to_string(), "soon".to_string())]);
        assert_eq!(RunRecord::from_map(&foreign), None);
    }

    #[test]
    fn a_number_that_is_not_one_is_an_error() {
        let map = BTreeMap::from([("seed".to_string(), "seven".to_string())]);
        let e = Metadata::from_map(&map).expect_err("not a number");
        assert!(e.0.contains("`seven` is not a number"), "{e}");
    }
}

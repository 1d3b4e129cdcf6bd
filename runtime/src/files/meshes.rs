//! A URDF arm's meshes packaged with a trace: every `<mesh filename>` that names a local file
//! (a path, relative to the URDF's directory, or a `file://` URL) is copied into a directory
//! beside the trace and the trace's `/robot_description` refers to the copy by its absolute
//! `file://` URL — what Foxglove's and Rerun's URDF loaders resolve from a URDF that came on a
//! topic, where there is no file to be relative to. `package://` and `http(s)://` references
//! stay as the file writes them (the viewers resolve them by their own settings).
//!
//! A local mesh that is not there is reported with its line in the URDF, and stays as written.

use std::{
    collections::BTreeMap,
    io,
    path::{Path, PathBuf},
};

/// A `<mesh filename="…">` of a URDF text: the filename as written (XML entities decoded), the
/// byte range of the attribute's value in the text, its line (1-based).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MeshRef {
    pub filename: String,
    pub range: std::ops::Range<usize>,
    pub line: usize,
}

/// Every mesh reference of `urdf`, in the text's order; none when it does not parse (a URDF
/// arm's file was checked when the robot loaded).
pub fn references(urdf: &str) -> Vec<MeshRef> {
    let Ok(doc) = roxmltree::Document::parse(urdf) else {
        return Vec::new();
    };
    doc.descendants()
        .filter(|n| n.has_tag_name("mesh"))
        .filter_map(|n| {
            let a = n.attributes().find(|a| a.name() == "filename")?;
            let range = a.range_value();
            Some(MeshRef {
                filename: a.value().to_string(),
                line: doc.text_pos_at(range.start).row as usize,
                range,
            })
        })
        .collect()
}

/// Where a mesh reference points.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// A file of this machine (a path relative to the URDF's directory resolved against it).
    Local(PathBuf),
    /// A URL the viewer resolves itself (`package://`, `http://`, …).
    Remote,
}

/// Where `filename`, written in a URDF in `urdf_dir`, points.
pub fn target(filename: &str, urdf_dir: &Path) -> Target {
    if let Some(path) = filename.strip_prefix("file://") {
        // file:///abs/path (an empty host) or file://localhost/abs/path.
        let path = path.strip_prefix("localhost").unwrap_or(path);
        return Target::Local(PathBuf::from(percent_decode(path)));
    }
    match filename.find("://") {
        Some(k)
            if k > 0
                && filename[..k]
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c)) =>
        {
            Target::Remote
        }
        _ => Target::Local(urdf_dir.join(filename)),
    }
}

/// A mesh copied beside the trace.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Asset {
    /// The filename as the URDF writes it.
    pub written: String,
    /// The file it named.
    pub source: PathBuf,
    /// Its copy, and the copy's `file://` URL.
    pub copy: PathBuf,
    pub url: String,
}

/// A local mesh that is not there.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Missing {
    pub written: String,
    pub line: usize,
    pub path: PathBuf,
}

/// What [`package`] did.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Packaged {
    /// The URDF with every copied mesh's filename replaced by its copy's URL.
    pub urdf: String,
    /// One per distinct file copied.
    pub assets: Vec<Asset>,
    pub missing: Vec<Missing>,
}

/// Copies the local meshes of `description` (a URDF whose meshes are written relative to
/// `urdf_dir`; `source` the URDF file's own text, for the lines of missing ones) into `dir`
/// (created when there is one to copy), and rewrites their references to the copies.
pub fn package(
    description: &str,
    source: &str,
    urdf_dir: &Path,
    dir: &Path,
) -> io::Result<Packaged> {
    let mut out = Packaged {
        urdf: description.to_string(),
        ..Packaged::default()
    };
    let lines: BTreeMap<&str, usize> = references(source)
        .into_iter()
        .rev()
        .map(|r| (source.get(r.range.clone()).unwrap_or_default(), r.line))
        .collect();
    let line_of = |written: &str| lines.get(written).copied().unwrap_or(0);
    // The file each copied source went to, by source.
    let mut copied: BTreeMap<PathBuf, usize> = BTreeMap::new();
    let mut names: Vec<String> = Vec::new();
    let mut edits: Vec<(std::ops::Range<usize>, usize)> = Vec::new();
    for r in references(description) {
        let Target::Local(path) = target(&r.filename, urdf_dir) else {
            continue;
        };
        if !path.is_file() {
            if !out.missing.iter().any(|m| m.written == r.filename) {
                out.missing.push(Missing {
                    line: line_of(&r.filename),
                    written: r.filename,
                    path,
                });
            }
            continue;
        }
        let source = path.canonicalize()?;
        let k = match copied.get(&source) {
            Some(&k) => k,
            None => {
                std::fs::create_dir_all(dir)?;
                let name = free_name(&source, &names);
                let copy = dir.canonicalize()?.join(&name);
                std::fs::copy(&source, &copy)?;
                names.push(name);
                out.assets.push(Asset {
                    written: r.filename.clone(),
                    url: file_url(&copy),
                    source: source.clone(),
                    copy,
                });
                copied.insert(source, out.assets.len() - 1);
                out.assets.len() - 1
            }
        };
        edits.push((r.range, k));
    }
    for (range, k) in edits.into_iter().rev() {
        out.urdf
            .replace_range(range, &xml_attribute(&out.assets[k].url));
    }
    Ok(out)
}

/// The file's name, or `stem_2.ext`, `stem_3.ext`, … when another file took it.
fn free_name(source: &Path, taken: &[String]) -> String {
    let file = source
        .file_name()
        .map_or_else(|| "mesh".to_string(), |f| f.to_string_lossy().into_owned());
    if !taken.contains(&file) {
        return file;
    }
    let (stem, ext) = match file.rfind('.') {
        Some(k) if k > 0 => (&file[..k], &file[k..]),
        _ => (file.as_str(), ""),
    };
    (2..)
        .map(|i| format!("{stem}_{i}{ext}"))
        .find(|n| !taken.contains(n))
        .unwrap_or(file.clone())
}

/// The media type of a mesh file by its extension.
pub fn media_type(path: &Path) -> &'static str {
    match path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .as_deref()
    {
        Some("stl") => "model/stl",
        Some("obj") => "model/obj",
        Some("dae") => "model/vnd.collada+xml",
        Some("glb") => "model/gltf-binary",
        Some("gltf") => "model/gltf+json",
        _ => "application/octet-stream",
    }
}

/// `file://` and the absolute path, each byte outside the unreserved set and `/` escaped.
pub fn file_url(path: &Path) -> String {
    format!(
        "file://{}",
        percent_encoded(&path.to_string_lossy(), b"-._~/")
    )
}

/// `text` with every byte but ASCII letters, digits and those of `keep` written `%XX`.
pub fn percent_encoded(text: &str, keep: &[u8]) -> String {
    let mut out = String::with_capacity(text.len());
    for b in text.bytes() {
        if b.is_ascii_alphanumeric() || keep.contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// `%XX` escapes decoded (a malformed one kept as written).
fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut k = 0;
    while k < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        match (
            bytes[k],
            bytes.get(k + 1).copied().and_then(hex),
            bytes.get(k + 2).copied().and_then(hex),
        ) {
            (b'%', Some(h), Some(l)) => {
                out.push((h * 16 + l) as u8);
                k += 3;
            }
            (b, _, _) => {
                out.push(b);
                k += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// A value for a double-quoted XML attribute.
fn xml_attribute(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_meshes_are_copied_once_and_referred_to_by_url() {
        let dir = std::env::temp_dir().join(format!("wmm-meshes-{}", std::process::id()));
        let urdf_dir = dir.join("robot");
        std::fs::create_dir_all(urdf_dir.join("meshes/a")).expect("dir");
        std::fs::create_dir_all(urdf_dir.join("meshes/b")).expect("dir");
        std::fs::write(urdf_dir.join("meshes/a/link.stl"), b"solid a").expect("write");
        std::fs::write(urdf_dir.join("meshes/b/link.stl"), b"solid b").expect("write");
        std::fs::write(urdf_dir.join("meshes/with space.stl"), b"solid c").expect("write");
        let absolute = file_url(
            &urdf_dir
                .join("meshes/with space.stl")
                .canonicalize()
                .expect("c"),
        );
        let urdf = format!(
            "<robot name=\"r\">\n\
             <link name=\"l1\"><visual><geometry><mesh filename=\"meshes/a/link.stl\"/></geometry></visual>\n\
             <collision><geometry><mesh filename=\"meshes/a/link.stl\"/></geometry></collision></link>\n\
             <link name=\"l2\"><visual><geometry><mesh filename=\"meshes/b/link.stl\" scale=\"1 1 1\"/></geometry></visual></link>\n\
             <link name=\"l3\"><visual><geometry><mesh filename=\"{absolute}\"/></geometry></visual></link>\n\
             <link name=\"l4\"><visual><geometry><mesh filename=\"package://p/m.dae\"/></geometry></visual></link>\n\
             <link name=\"l5\"><visual><geometry><mesh filename=\"meshes/gone.stl\"/></geometry></visual></link>\n\
             </robot>\n"
        );
        let out = package(&urdf, &urdf, &urdf_dir, &dir.join("trace.assets")).expect("package");
        let names: Vec<_> = out
            .assets
            .iter()
            .map(|a| {
                a.copy
                    .file_name()
                    .expect("name")
                    .to_string_lossy()
                    .into_owned()
            })
            .collect();
        assert_eq!(names, ["link.stl", "link_2.stl", "with space.stl"]);
        for a in &out.assets {
            assert_eq!(
                std::fs::read(&a.copy).expect("copy"),
                std::fs::read(&a.source).expect("source")
            );
            assert!(
                a.url.starts_with("file:///") && !a.url.contains(' '),
                "{}",
                a.url
            );
            assert_eq!(
                target(&a.url, Path::new("/")),
                Target::Local(a.copy.clone())
            );
        }
        let refs: Vec<_> = references(&out.urdf)
            .into_iter()
            .map(|r| r.filename)
            .collect();
        assert_eq!(
            refs,
            [
                out.assets[0].url.as_str(),
                &out.assets[0].url,
                &out.assets[1].url,
                &out.assets[2].url,
                "package://p/m.dae",
                "meshes/gone.stl"
            ]
        );
        assert_eq!(out.missing.len(), 1);
        assert_eq!(
            (out.missing[0].written.as_str(), out.missing[0].line),
            ("meshes/gone.stl", 7)
        );
        // Nothing to copy: no directory made.
        let none = package(
            "<robot name=\"r\"/>",
            "",
            &urdf_dir,
            &dir.join("none.assets"),
        )
        .expect("ok");
        assert!(none.assets.is_empty() && !dir.join("none.assets").exists());
        std::fs::remove_dir_all(&dir).expect("clean");
    }

    #[test]
    fn urls_and_paths_are_told_apart() {
        let d = Path::new("/r");
        assert_eq!(target("m.stl", d), Target::Local("/r/m.stl".into()));
        assert_eq!(target("/abs/m.stl", d), Target::Local("/abs/m.stl".into()));
        assert_eq!(
            target("file:///a%20b/m.stl", d),
            Target::Local("/a b/m.stl".into())
        );
        assert_eq!(
            target("file://localhost/a/m.stl", d),
            Target::Local("/a/m.stl".into())
        );
        assert_eq!(target("package://pkg/m.stl", d), Target::Remote);
        assert_eq!(target("https://x.org/m.stl", d), Target::Remote);
        assert_eq!(percent_decode("%zz%41"), "%zzA");
    }
}

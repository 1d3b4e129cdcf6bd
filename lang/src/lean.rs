//! A mission checked a task at a time, in memory that does not grow with its tasks: the file
//! parsed once with its tasks reported and dropped ([`check_by_tasks`]: the other items and
//! the states' names kept), then each task parsed again and checked — against the mission and
//! against the robot and the scene — and dropped in turn ([`ByTasks::finish`]). The same
//! diagnostics as [`crate::check`] and [`crate::facts::check`], in the same order (the checks
//! are the same code, taking the tasks one at a time there too); for `wmm check` of large
//! missions (a 1 M-line mission's syntax tree is several hundred megabytes).

use crate::{
    FileRef, References,
    ast::{self, Item},
    check::MissionCheck,
    diag::Diagnostic,
    facts::{Facts, FactsCheck},
    params::Params,
    parse::{self, StateDecl},
};

/// A mission parsed without its tasks ([`check_by_tasks`]).
pub struct ByTasks<'s> {
    src: &'s str,
    file: ast::File,
    states: Vec<StateDecl>,
    /// The syntax problems, then those of the parameters' uses outside tasks.
    diagnostics: Vec<Diagnostic>,
    params: Option<Params>,
    references: References,
}

impl std::fmt::Debug for ByTasks<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ByTasks")
            .field("states", &self.states.len())
            .field("diagnostics", &self.diagnostics.len())
            .field("references", &self.references)
            .finish_non_exhaustive()
    }
}

/// What [`ByTasks::finish`] found.
#[derive(Debug)]
pub struct CheckedByTasks {
    /// The compilation's diagnostics (as [`crate::Compiled::diagnostics`]).
    pub diagnostics: Vec<Diagnostic>,
    /// Those against the facts (as [`crate::facts::check`]'s).
    pub facts: Vec<Diagnostic>,
    /// The recorded inputs the tasks name (as [`References::inputs`]).
    pub inputs: Vec<FileRef>,
    /// The mission's name and its numbers of tasks and final states (as
    /// [`crate::Compiled::outline`]).
    pub outline: Option<(String, usize, usize)>,
}

/// Parses `src` keeping all but its tasks, and resolves the parameters of what it kept.
pub fn check_by_tasks<'s>(src: &'s str, overrides: &[(String, String)]) -> ByTasks<'s> {
    let (mut file, states, mut diagnostics) = parse::parse_skeleton(src);
    let params = file.mission.as_mut().map(|m| {
        let params = Params::declare(m, overrides, &mut diagnostics);
        for item in &mut m.items {
            params.substitute(item, &mut diagnostics);
        }
        params
    });
    let references = References::of(&file);
    ByTasks {
        src,
        file,
        states,
        diagnostics,
        params,
        references,
    }
}

impl ByTasks<'_> {
    /// The robot and the scene the mission names (its tasks' inputs come with
    /// [`ByTasks::finish`]).
    pub fn references(&self) -> &References {
        &self.references
    }

    /// Each task parsed again, checked and dropped; every diagnostic.
    pub fn finish(self, facts: &mut Facts<'_>) -> CheckedByTasks {
        let ByTasks {
            src,
            file,
            states,
            mut diagnostics,
            params,
            references: _,
        } = self;
        let (Some(m), Some(params)) = (&file.mission, &params) else {
            return CheckedByTasks {
                diagnostics,
                facts: Vec::new(),
                inputs: Vec::new(),
                outline: None,
            };
        };
        let mut out = Vec::new();
        let decls = states.iter().map(|(name, at)| (name, at.is_some()));
        let mut mission = MissionCheck::begin(m, decls, &mut out);
        let mut against = FactsCheck::begin(m, facts.robot.as_ref(), facts.scene.as_ref());
        let mut inputs = Vec::new();
        let mut tasks = parse::Tasks::new(src);
        let mut count = 0;
        for at in states.iter().filter_map(|(_, at)| *at) {
            // The parser found a task there: it finds the same one again.
            let Some(mut item) = tasks.at(at) else {
                continue;
            };
            params.substitute(&mut item, &mut diagnostics);
            let Item::Task(t) = &item else {
                continue;
            };
            count += 1;
            mission.task(t, &mut out);
            against.task(t, facts.exists);
            crate::task_inputs(t, &mut inputs);
        }
        drop(tasks);
        mission.end(m, &mut out);
        out.sort_by_key(|d| d.labels.first().map_or(0, |l| l.span.start));
        diagnostics.extend(out);
        diagnostics.sort_by_key(|d| d.labels.first().map_or(0, |l| l.span.start));
        CheckedByTasks {
            diagnostics,
            facts: against.end(),
            inputs,
            outline: Some((m.name.node.clone(), count, m.finals().count())),
        }
    }
}

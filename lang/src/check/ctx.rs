//! What the checks of one task need to know of the mission.

use std::collections::BTreeMap;

use crate::{
    ast::Constraint,
    ir::{self},
    span::Span,
};

/// What the checks of one task need to know of the mission.
pub(crate) struct Ctx<'m> {
    /// The states' numbers by name.
    pub(crate) states: super::states::StateIndex<'m>,
    pub(crate) constraints: BTreeMap<&'m str, &'m Constraint>,
    pub(crate) operational: ir::Operational,
    pub(crate) scene: bool,
    /// The mission's `blend`, s, and where it is written.
    pub(crate) blend: Option<(f64, Span)>,
    /// The mission's `takeover dwell`, s, and where it is written.
    pub(crate) dwell: Option<(f64, Span)>,
    /// The names of `states` and of `constraints`, in order, listed once for every "did you
    /// mean" of the file (the states' when the first is needed: most files need none).
    pub(crate) state_names: std::cell::OnceCell<Vec<&'m str>>,
    pub(crate) constraint_names: Vec<&'m str>,
    pub(crate) searches: crate::suggest::Searches,
}

impl<'m> Ctx<'m> {
    /// The state names in order.
    pub(crate) fn state_names(&self) -> &[&'m str] {
        self.state_names.get_or_init(|| {
            let mut names: Vec<&str> = self.states.keys().copied().collect();
            names.sort_unstable();
            names
        })
    }
}

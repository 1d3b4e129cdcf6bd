//! Guards: comparisons of the right dimension, and transitions shadowed by an earlier one
//! (implication between guards).

use super::{ctx::Ctx, quantities::expect_dim};

use crate::{
    ast::{self, Cmp, Guard},
    diag::Diagnostic,
    ir::Sensor,
    units::{Dim, sensor_dim, si_value},
};

/// Pairs of atoms beyond which [`shadows`] only recognises identical guards.
pub(crate) const IMPLIES_LIMIT: usize = 1024;

/// Atom pairs the shadowing test may compare within one task ([`shadow_cost`] summed over the
/// pairs of transitions tested): once spent, the task's later
/// transitions are not tested, so that a task of a hundred thousand transitions is still checked
/// in linear time. About 1,400 transitions of one comparison each are tested in full.
pub(crate) const SHADOW_BUDGET: usize = 1 << 20;

/// What [`shadows`] costs of [`SHADOW_BUDGET`] on guards of these numbers of atoms: the pairs
/// it compares, or, beyond [`IMPLIES_LIMIT`], the atoms of the two keys it builds.
pub(crate) fn shadow_cost(earlier: usize, later: usize) -> usize {
    match earlier.saturating_mul(later) {
        pairs if pairs > IMPLIES_LIMIT => earlier + later,
        pairs => pairs.max(1),
    }
}

/// Whether the later transition can never fire because the earlier one always fires first:
/// its guard implies the earlier one's and it waits at least as long. `sizes` are the two
/// guards' numbers of atoms.
pub(crate) fn shadows(
    earlier: &ast::Transition,
    later: &ast::Transition,
    sizes: (usize, usize),
) -> bool {
    let hold = |t: &ast::Transition| t.hold.as_deref().and_then(si_value).map_or(0.0, |h| h.0);
    if hold(later) < hold(earlier) {
        return false;
    }
    // The structural test compares sub-guards pairwise: keep it to guards of a sensible size
    // (beyond, only identical guards are recognised), so that no input makes it quadratic.
    if sizes.0.saturating_mul(sizes.1) > IMPLIES_LIMIT {
        return guard_key(&later.guard) == guard_key(&earlier.guard);
    }
    implies(&later.guard, &earlier.guard)
}

/// A sufficient test that `a` implies `b` (whenever `a` holds, `b` does), by structure: an
/// atom implies itself or a wider comparison of the same sensor; `not x` implies `not y` when
/// `y` implies `x`. Depth is bounded by the parser's nesting limit.
pub(crate) fn implies(a: &Guard, b: &Guard) -> bool {
    match (a, b) {
        (_, Guard::Or(v)) if v.iter().any(|x| implies(a, x)) => true,
        (Guard::And(v), _) if v.iter().any(|x| implies(x, b)) => true,
        (_, Guard::And(v)) => v.iter().all(|x| implies(a, x)),
        (Guard::Or(v), _) => v.iter().all(|x| implies(x, b)),
        (Guard::Not(x, _), Guard::Not(y, _)) => implies(y, x),
        (Guard::Done(_), Guard::Done(_)) | (Guard::Contact(_), Guard::Contact(_)) => true,
        (Guard::Compare(x), Guard::Compare(y)) | (Guard::Signal(x), Guard::Signal(y))
            if x.sensor.node == y.sensor.node =>
        {
            let (Some((xv, _)), Some((yv, _))) = (si_value(&x.value), si_value(&y.value)) else {
                return false;
            };
            // x's set within y's set.
            match (x.cmp.node, y.cmp.node) {
                (Cmp::Gt, Cmp::Gt) | (Cmp::Ge, Cmp::Ge) | (Cmp::Gt, Cmp::Ge) => xv >= yv,
                (Cmp::Ge, Cmp::Gt) => xv > yv,
                (Cmp::Lt, Cmp::Lt) | (Cmp::Le, Cmp::Le) | (Cmp::Lt, Cmp::Le) => xv <= yv,
                (Cmp::Le, Cmp::Lt) => xv < yv,
                _ => false,
            }
        }
        _ => false,
    }
}

/// A comparison's sensor exists and its value has the sensor's dimension.
pub(crate) fn compare(c: &ast::Comparison, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
    let (sensor, value) = (&c.sensor, &c.value);
    let Some(s) = Sensor::ALL.iter().find(|s| s.name() == sensor.node) else {
        let names: Vec<&str> = Sensor::ALL.iter().map(|s| s.name()).collect();
        out.push(crate::codes::check::unknown_sensor(
            &sensor.node,
            &names,
            sensor.span,
        ));
        return;
    };
    if matches!(s, Sensor::Distance | Sensor::SurfaceDistance) && !ctx.scene {
        out.push(crate::codes::check::no_scene(
            crate::codes::check::NeedsScene::Sensor(s.name()),
            sensor.span,
        ));
    }
    if *s == Sensor::OrientationError && !ctx.operational.has_orientation() {
        out.push(crate::codes::check::no_orientation(
            crate::codes::check::Orientation::Guard,
            ctx.operational.name(),
            sensor.span,
        ));
    }
    let dim = sensor_dim(*s);
    if dim == Dim::NONE && value.unit.is_none() {
        return;
    }
    if let Some(v) = expect_dim(value, dim, quoted(*s), out)
        && *s == Sensor::Elapsed
        && v < 0.0
    {
        out.push(crate::codes::check::negative_time(None, value.span));
    }
}

/// The sensor's name in backquotes, as the diagnostics name it (made once, not per guard).
fn quoted(s: Sensor) -> &'static str {
    static QUOTED: std::sync::OnceLock<Vec<(Sensor, String)>> = std::sync::OnceLock::new();
    QUOTED
        .get_or_init(|| {
            Sensor::ALL
                .iter()
                .map(|s| (*s, format!("`{}`", s.name())))
                .collect()
        })
        .iter()
        .find(|(x, _)| *x == s)
        .map_or("a sensor", |(_, q)| q.as_str())
}

/// The guard in canonical text (single spaces, values in SI), to compare guards.
pub(crate) fn guard_key(g: &Guard) -> String {
    crate::text::guard_text(g, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The guard of the `k`-th transition of the first task of a one-task mission.
    fn guards(lines: &str) -> Vec<Guard> {
        let src = format!("mission \"m\" {{ task a {{ {lines} }} final z }}");
        let (file, diags) = crate::parse::parse(&src);
        assert!(diags.is_empty(), "{diags:?}");
        let m = file.mission.expect("parsed");
        let t = m.tasks().next().expect("a task");
        t.body
            .iter()
            .filter_map(|s| match s {
                crate::ast::Statement::Transition(tr) => Some(tr.guard.clone()),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn implication_between_guards() {
        let g = guards(
            "on force > 2 N -> z on force > 5 N -> z on force >= 2 N -> z on force > 2 N and done -> z \
             on not force > 5 N -> z on not force > 2 N -> z on error < 2 mm or done -> z \
             on error < 1 mm -> z on signal s > 1 -> z on signal t > 2 -> z",
        );
        let yes = [(1, 0), (0, 2), (3, 0), (5, 4), (7, 6), (3, 3)];
        for (a, b) in yes {
            assert!(implies(&g[a], &g[b]), "{a} ⇒ {b}");
        }
        let no = [(0, 1), (2, 0), (4, 5), (6, 7), (9, 8), (0, 4)];
        for (a, b) in no {
            assert!(!implies(&g[a], &g[b]), "not {a} ⇒ {b}");
        }
    }
}

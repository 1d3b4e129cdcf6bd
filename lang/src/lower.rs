//! Lowering a checked AST to the plain-data IR: names to indices, quantities to SI.
//!
//! Only called on a mission without errors; what the checks guarantee is relied upon here
//! (every target exists, every unit is known and of the right dimension).

use std::collections::BTreeMap;

use crate::{
    ast::{self, Guard, Item, Statement},
    check::si_value,
    ir,
};

/// Lowers a checked file. A file the checks passed always has a mission, a robot and a period.
pub fn lower(file: &ast::File) -> ir::Mission {
    let Some(m) = &file.mission else {
        unreachable!("lowering is only called on a checked mission")
    };
    let mut ids = BTreeMap::new();
    let mut order = Vec::new();
    for item in &m.items {
        let name = match item {
            Item::Task(t) => &t.name.node,
            Item::Final(f) => &f.name.node,
            _ => continue,
        };
        if !ids.contains_key(name.as_str()) {
            ids.insert(name.as_str(), order.len());
            order.push(item);
        }
    }
    let si = |q: &ast::Quantity| si_value(q).map_or(q.value, |(v, _)| v);
    let mut robot = String::new();
    let mut period_s = 0.0;
    for item in &m.items {
        match item {
            Item::Robot(r) if robot.is_empty() => robot = r.node.clone(),
            Item::Period(q) if period_s == 0.0 => period_s = si(q),
            _ => {}
        }
    }
    let states = order
        .iter()
        .map(|item| match item {
            Item::Task(t) => ir::State {
                name: t.name.node.clone(),
                kind: ir::StateKind::Task(lower_task(t, &ids, &si)),
            },
            Item::Final(f) => ir::State {
                name: f.name.node.clone(),
                kind: ir::StateKind::Final {
                    outcome: if f.failure.is_some() {
                        ir::Outcome::Failure
                    } else {
                        ir::Outcome::Success
                    },
                },
            },
            _ => unreachable!("only states are ordered"),
        })
        .collect();
    let initial = order
        .iter()
        .position(|i| matches!(i, Item::Task(_)))
        .unwrap_or(0);
    ir::Mission {
        name: m.name.node.clone(),
        robot,
        period_s,
        initial,
        states,
        params: Vec::new(),
        weight: m
            .items
            .iter()
            .find_map(|i| match i {
                Item::Weight(w) if w.node == "inertia" => Some(ir::Weight::Inertia),
                Item::Weight(_) => Some(ir::Weight::Identity),
                _ => None,
            })
            .unwrap_or_default(),
    }
}

fn lower_task(
    t: &ast::Task,
    ids: &BTreeMap<&str, usize>,
    si: &impl Fn(&ast::Quantity) -> f64,
) -> ir::Task {
    let mut motion = None;
    let mut transitions = Vec::new();
    for s in &t.body {
        match s {
            Statement::Move(mv) => {
                motion.get_or_insert(ir::Motion::MoveTo {
                    target: [si(&mv.target.x), si(&mv.target.y)],
                    profile: ir::Trapezoid {
                        vmax_mps: si(&mv.profile.vmax),
                        amax_mps2: si(&mv.profile.amax),
                    },
                });
            }
            Statement::Transition(tr) => {
                transitions.push(ir::Transition {
                    guard: lower_guard(&tr.guard, si),
                    hold_s: tr.hold.as_ref().map(si),
                    target: ids[tr.target.node.as_str()],
                    text: format!(
                        "{}{}",
                        guard_text(&tr.guard, false),
                        tr.hold
                            .as_ref()
                            .map_or(String::new(), |h| format!(" for {}", quantity_text(h)))
                    ),
                });
            }
        }
    }
    ir::Task {
        motion,
        transitions,
    }
}

/// The IR of a checked guard (depth bounded by the parser).
fn lower_guard(g: &Guard, si: &impl Fn(&ast::Quantity) -> f64) -> ir::Guard {
    match g {
        Guard::Done(_) => ir::Guard::Done,
        Guard::Compare {
            sensor, cmp, value, ..
        } => ir::Guard::Compare {
            sensor: *ir::Sensor::ALL
                .iter()
                .find(|s| s.name() == sensor.node)
                .unwrap_or(&ir::Sensor::Elapsed),
            cmp: cmp.node,
            value: si(value),
        },
        Guard::Not(inner, _) => ir::Guard::Not(Box::new(lower_guard(inner, si))),
        Guard::And(a, b) => ir::Guard::And(vec![lower_guard(a, si), lower_guard(b, si)]),
        Guard::Or(a, b) => ir::Guard::Or(vec![lower_guard(a, si), lower_guard(b, si)]),
    }
}

/// A quantity as written: `30 s`.
fn quantity_text(q: &ast::Quantity) -> String {
    match &q.unit {
        Some(u) => format!("{} {}", q.value, u.node),
        None => q.value.to_string(),
    }
}

/// A guard as text with single spaces and parentheses where precedence needs them; with
/// `si`, values in SI units (to compare guards whatever their units).
pub fn guard_text(g: &Guard, si: bool) -> String {
    let q = |v: &ast::Quantity| {
        if si {
            si_value(v).map_or(f64::NAN, |(x, _)| x).to_string()
        } else {
            quantity_text(v)
        }
    };
    match g {
        Guard::Done(_) => "done".into(),
        Guard::Compare {
            sensor, cmp, value, ..
        } => format!("{} {} {}", sensor.node, cmp.node.as_str(), q(value)),
        Guard::Not(inner, _) => match **inner {
            Guard::And(..) | Guard::Or(..) => format!("not ({})", guard_text(inner, si)),
            _ => format!("not {}", guard_text(inner, si)),
        },
        Guard::And(a, b) => {
            let side = |x: &Guard| match x {
                Guard::Or(..) => format!("({})", guard_text(x, si)),
                _ => guard_text(x, si),
            };
            format!("{} and {}", side(a), side(b))
        }
        Guard::Or(a, b) => format!("{} or {}", guard_text(a, si), guard_text(b, si)),
    }
}

//! Lowering a checked AST to the plain-data IR: names to indices, quantities to SI.
//!
//! Only called on a mission without errors; what the checks guarantee is relied upon here
//! (every target exists, every unit is known and of the right dimension).

use std::collections::HashMap;

use crate::name::FxBuild;

use crate::{
    ast::{self, Guard, Item, Statement},
    ir,
    text::guard_text,
    text::quantity_text,
    units::si_value,
};

fn si(q: &ast::Quantity) -> f64 {
    si_value(q).map_or(q.value, |(v, _)| v)
}

/// Lowers a checked file. A file the checks passed always has a mission, a robot and a period.
pub fn lower(file: &ast::File) -> ir::Mission {
    let Some(m) = &file.mission else {
        unreachable!("lowering is only called on a checked mission")
    };
    let mut ids: HashMap<&str, usize, FxBuild> = HashMap::default();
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
    let constraints: Vec<ir::Constraint> = m.constraints().map(lower_constraint).collect();
    let constraint_ids: HashMap<&str, usize, FxBuild> = m
        .constraints()
        .enumerate()
        .map(|(k, c)| (c.name.node.as_str(), k))
        .collect();
    let mut mission = ir::Mission {
        name: m.name.node.clone(),
        robot: String::new(),
        period_s: 0.0,
        initial: 0,
        states: Vec::new(),
        params: Vec::new(),
        weight: ir::Weight::Identity,
        scene: None,
        control: ir::Control::Kinematic,
        operational: m.operational(),
        actuator_period_s: None,
        blend_s: ir::DEFAULT_BLEND_S,
        slow_down_alpha: None,
        slow_down_redundancy: None,
        alpha_max: ir::AlphaMax::default(),
        takeover_margin: ir::DEFAULT_TAKEOVER_MARGIN,
        takeover_dwell_s: None,
        contact_threshold_n: None,
        constraints,
    };
    // Every header item is given at most once (checked).
    for item in &m.items {
        match item {
            Item::Robot(r) => mission.robot = r.node.clone(),
            Item::Scene(s) => mission.scene = Some(s.node.to_string()),
            Item::Period(q) => mission.period_s = si(q),
            Item::ActuatorPeriod(q) => mission.actuator_period_s = Some(si(q)),
            Item::Blend(q) => mission.blend_s = si(q),
            Item::ContactAt(q) => mission.contact_threshold_n = Some(si(q)),
            Item::Takeover(t) => {
                if let Some(q) = &t.margin {
                    mission.takeover_margin = si(q);
                }
                mission.takeover_dwell_s = t.dwell.as_ref().map(si);
            }
            Item::SlowDown(c) if c.sensor.node == "redundancy" => {
                mission.slow_down_redundancy = Some(si(&c.value));
            }
            Item::SlowDown(c) => mission.slow_down_alpha = Some(si(&c.value)),
            Item::AlphaMax(ast::AlphaMax::Value(q)) => {
                mission.alpha_max = ir::AlphaMax::Value(si(q))
            }
            Item::AlphaMax(ast::AlphaMax::Armijo(_)) => mission.alpha_max = ir::AlphaMax::Armijo,
            Item::Weight(w) if w.node == "inertia" => mission.weight = ir::Weight::Inertia,
            Item::Control(c) if c.node == "torque" => mission.control = ir::Control::Torque,
            _ => {}
        }
    }
    mission.states = order
        .iter()
        .map(|item| match item {
            Item::Task(t) => ir::State {
                name: t.name.node.to_string(),
                kind: ir::StateKind::Task(lower_task(t, &ids, &constraint_ids)),
            },
            Item::Final(f) => ir::State {
                name: f.name.node.to_string(),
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
    mission.initial = order
        .iter()
        .position(|i| matches!(i, Item::Task(_)))
        .unwrap_or(0);
    mission
}

fn lower_constraint(c: &ast::Constraint) -> ir::Constraint {
    let names = || {
        c.potential.args.iter().filter_map(|a| match a {
            ast::Arg::Name(n) => Some(n.node.clone()),
            ast::Arg::Normal(_) => None,
        })
    };
    let potential = match c.potential.kind.node.as_str() {
        "obstacle_distance" => ir::Potential::ObstacleDistance {
            body: if names().any(|n| n == "arm") {
                ir::Body::Arm
            } else {
                ir::Body::Platform
            },
        },
        "joint_limits" => ir::Potential::JointLimits {
            joints: names().map(String::from).collect(),
        },
        "impact_reduction" => ir::Potential::ImpactReduction {
            normal: c
                .potential
                .args
                .iter()
                .find_map(|a| match a {
                    ast::Arg::Normal(d) => Some(lower_direction(d)),
                    ast::Arg::Name(_) => None,
                })
                .unwrap_or(ir::Direction::Vector([1.0, 0.0, 0.0])),
        },
        "tip_over" => ir::Potential::TipOver,
        "slip" => ir::Potential::Slip,
        _ => ir::Potential::Manipulability,
    };
    let mut out = ir::Constraint {
        name: c.name.node.to_string(),
        potential,
        gain: ir::DEFAULT_GAIN,
        activate: None,
        release: None,
        blend_s: None,
        takeover_margin: None,
        takeover_dwell_s: None,
        filter_gain: 1.0,
        default: c.default.is_some(),
        always: c.always.is_some(),
    };
    let threshold = |t: &ast::Comparison| ir::Threshold {
        cmp: t.cmp.node,
        value: si(&t.value),
    };
    for st in &c.body {
        match st {
            ast::ConstraintStmt::Gain(q) => out.gain = si(q),
            ast::ConstraintStmt::Blend(q) => out.blend_s = Some(si(q)),
            ast::ConstraintStmt::Takeover(t) => {
                out.takeover_margin = t.margin.as_ref().map(si);
                out.takeover_dwell_s = t.dwell.as_ref().map(si);
            }
            ast::ConstraintStmt::FilterGain(q) => out.filter_gain = si(q),
            ast::ConstraintStmt::Activate(t) => out.activate = Some(threshold(t)),
            ast::ConstraintStmt::Release(t) => out.release = Some(threshold(t)),
        }
    }
    out
}

fn lower_direction(d: &ast::Direction) -> ir::Direction {
    match d {
        ast::Direction::Surface(s) => ir::Direction::Surface(s.node.to_string()),
        ast::Direction::Vector(v, _) => {
            let mut n = [0.0; 3];
            for (x, q) in n.iter_mut().zip(v) {
                *x = si(q);
            }
            let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            ir::Direction::Vector(n.map(|x| x / norm))
        }
    }
}

fn trapezoid(t: &ast::Trapezoid) -> ir::Trapezoid {
    ir::Trapezoid {
        vmax_mps: si(&t.vmax),
        amax_mps2: si(&t.amax),
        angular: t.angular.as_ref().map(|wa| (si(&wa.0), si(&wa.1))),
    }
}

fn lower_task(
    t: &ast::Task,
    ids: &HashMap<&str, usize, FxBuild>,
    constraints: &HashMap<&str, usize, FxBuild>,
) -> ir::Task {
    let mut task = ir::Task {
        motion: None,
        push: None,
        uses: Vec::new(),
        ignores: Vec::new(),
        carry: None,
        transitions: Vec::new(),
    };
    let coords = |p: &ast::Point| p.coords.iter().map(si).collect::<Vec<f64>>();
    for s in &t.body {
        match s {
            Statement::Move(mv) => {
                task.motion.get_or_insert_with(|| match &mv.path {
                    ast::Path::To { via, target } => ir::Motion::MoveTo {
                        via: via.iter().map(coords).collect(),
                        target: coords(target),
                        profile: trapezoid(&mv.profile),
                    },
                    ast::Path::Tangent { surface, distance } => ir::Motion::Tangent {
                        surface: surface.node.to_string(),
                        distance_m: si(distance),
                        profile: trapezoid(&mv.profile),
                    },
                });
            }
            Statement::Hold(_) => {
                task.motion.get_or_insert(ir::Motion::Hold);
            }
            Statement::Teleop(tp) => {
                task.motion.get_or_insert_with(|| ir::Motion::Teleop {
                    source: tp.source.node.clone(),
                    limits: trapezoid(&tp.limits),
                });
            }
            Statement::Push(p) => {
                task.push.get_or_insert_with(|| ir::Push {
                    force_n: si(&p.force),
                    surface: p.surface.node.to_string(),
                    kp: p.gains.as_ref().map_or(ir::DEFAULT_FORCE_KP, |g| si(&g.kp)),
                    ki: p.gains.as_ref().map_or(ir::DEFAULT_FORCE_KI, |g| si(&g.ki)),
                });
            }
            Statement::Use(u) => task.uses.push(ir::Use {
                constraint: constraints[u.constraint.node.as_str()],
                within: u.within.as_ref().map(|(d, s)| (si(d), s.node.to_string())),
                release_m: u.within.as_ref().map(|(d, _)| {
                    u.release
                        .as_ref()
                        .map_or(ir::USE_RELEASE_FACTOR * si(d), si)
                }),
            }),
            Statement::Ignore(c) => task.ignores.push(constraints[c.node.as_str()]),
            Statement::Carry(c) => {
                task.carry.get_or_insert(ir::Payload {
                    mass_kg: c.mass.as_ref().map_or(0.0, si),
                    com_m: crate::units::carry_com_si(c),
                });
            }
            Statement::Transition(tr) => {
                task.transitions.push(ir::Transition {
                    guard: lower_guard(&tr.guard),
                    hold_s: tr.hold.as_deref().map(si),
                    target: ids[tr.target.node.as_str()],
                    text: {
                        let mut text = guard_text(&tr.guard, false);
                        if let Some(h) = &tr.hold {
                            text.push_str(" for ");
                            text.push_str(&quantity_text(h));
                        }
                        text
                    },
                });
            }
        }
    }
    task
}

/// The IR of a checked guard (depth bounded by the parser).
fn lower_guard(g: &Guard) -> ir::Guard {
    match g {
        Guard::Done(_) => ir::Guard::Done,
        Guard::Contact(_) => ir::Guard::Contact,
        Guard::Compare(c) => ir::Guard::Compare {
            sensor: *ir::Sensor::ALL
                .iter()
                .find(|s| s.name() == c.sensor.node)
                .unwrap_or(&ir::Sensor::Elapsed),
            cmp: c.cmp.node,
            value: si(&c.value),
        },
        Guard::Signal(c) => ir::Guard::Signal {
            name: c.sensor.node.to_string(),
            cmp: c.cmp.node,
            value: si(&c.value),
        },
        Guard::Not(inner, _) => ir::Guard::Not(Box::new(lower_guard(inner))),
        Guard::And(v) => ir::Guard::And(v.iter().map(lower_guard).collect()),
        Guard::Or(v) => ir::Guard::Or(v.iter().map(lower_guard).collect()),
    }
}

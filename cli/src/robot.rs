//! `wmm robot FILE [--json] [--at STATE.json] [--op OP]`: what the model makes of a robot file:
//! wheels by type, dimensions, degrees of mobility and steerability, Campion's type, control
//! inputs; with `--at`, the kinematic quantities at a state. `wmm robot FILE --urdf`: the robot
//! as a URDF.

use std::{fmt::Write as _, path::Path};

use nalgebra::{DMatrix, Isometry3};
use serde_json::{Value, json};
use wmm_runtime::{
    Wmm,
    dynamics::{Tree, operational_inverse_inertia, reduced},
    model::{JointKind, Operational, WheelKind},
};

use crate::{exit::Exit, load};

/// Operational coordinates for `--at`, as the CLI spells them.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Op {
    Planar,
    Position,
    PositionYaw,
    Pose,
}

impl From<Op> for Operational {
    fn from(op: Op) -> Self {
        match op {
            Op::Planar => Operational::Planar,
            Op::Position => Operational::Position,
            Op::PositionYaw => Operational::PositionYaw,
            Op::Pose => Operational::Pose,
        }
    }
}

fn matrix(m: &DMatrix<f64>) -> Value {
    json!(
        (0..m.nrows())
            .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    )
}

fn transform(t: &Isometry3<f64>) -> Value {
    matrix(&DMatrix::from_fn(4, 4, |i, j| t.to_homogeneous()[(i, j)]))
}

fn wheel_kind(k: WheelKind) -> &'static str {
    match k {
        WheelKind::Fixed => "fixed",
        WheelKind::Steerable => "steerable",
        WheelKind::Castor { .. } => "castor",
        WheelKind::Swedish { .. } => "swedish",
    }
}

/// Names of the control inputs, in u order.
fn inputs(m: &Wmm) -> Vec<String> {
    (0..m.ndof()).map(|k| m.input_name(k)).collect()
}

fn model_json(m: &Wmm) -> Value {
    let joints: Vec<Value> = m
        .arm
        .joints
        .iter()
        .enumerate()
        .map(|(k, j)| {
            let c = m.coupling(k);
            json!({
                "name": j.name,
                "coordinate": m.arm_joint(c.coord).name,
                "mimic": j.mimic.map(|_| json!({"multiplier": c.scale, "offset": c.offset})),
                "type": match j.kind { JointKind::Revolute => "revolute", JointKind::Prismatic => "prismatic" },
                "placement": transform(&j.placement),
                "axis": [j.axis.x, j.axis.y, j.axis.z],
                "limits": {"lower": j.limits.lower, "upper": j.limits.upper,
                           "velocity": j.limits.velocity, "effort": j.limits.effort},
                "link": {"mass": j.link.mass, "com": [j.link.com.x, j.link.com.y, j.link.com.z],
                         "inertia": matrix(&DMatrix::from_fn(3, 3, |r, c| j.link.inertia[(r, c)]))},
            })
        })
        .collect();
    let wheels: Vec<Value> = m
        .wheels
        .iter()
        .map(|w| {
            let mut v = json!({
                "name": w.name, "type": wheel_kind(w.kind), "l": w.l, "alpha": w.alpha,
                "beta": w.beta, "r": w.r, "spin_inertia": w.spin_inertia,
                "steer_inertia": w.steer_inertia, "actuated": w.actuated,
                "steer_actuated": w.steer_actuated,
            });
            match w.kind {
                WheelKind::Castor { d } => v["d"] = json!(d),
                WheelKind::Swedish { gamma } => v["gamma"] = json!(gamma),
                _ => {}
            }
            v
        })
        .collect();
    json!({
        "name": m.name,
        "n": m.n(),
        "ndof": m.ndof(),
        "delta_mob": m.delta_mob(),
        "delta_st": m.delta_st(),
        "delta_man": m.delta_man(),
        "campion_type": m.campion.name(),
        "control_inputs": inputs(m),
        "platform": {"mass": m.platform.mass,
                     "com": [m.platform.com.x, m.platform.com.y, m.platform.com.z],
                     "inertia": matrix(&DMatrix::from_fn(3, 3, |r, c| m.platform.inertia[(r, c)]))},
        "arm": {"mount": transform(&m.arm.mount), "tool": transform(&m.arm.tool), "joints": joints},
        "wheels": wheels,
        "home": m.home,
    })
}

/// Reads `{"q": [...], "u": [...]}`; `u` is optional (zero).
fn read_state(path: &Path, m: &Wmm) -> Result<(Vec<f64>, Vec<f64>), Exit> {
    let text = load::read(path)?;
    let bad = |msg: String| {
        eprintln!("error: `{}`: {msg}", path.display());
        eprintln!(
            "  help: write {{\"q\": [...]}} with the {} values of q in the order [q_m, x, y, theta, phi, beta_oc, beta_c]",
            m.n()
        );
        Exit::InvalidInput
    };
    let v: Value = serde_json::from_str(&text).map_err(|e| {
        bad(format!(
            "not JSON: {e} (line {}, column {})",
            e.line(),
            e.column()
        ))
    })?;
    let q = v
        .get("q")
        .and_then(Value::as_array)
        .ok_or_else(|| bad("no array `q`".into()))?;
    let q: Option<Vec<f64>> = q.iter().map(Value::as_f64).collect();
    let q = q.ok_or_else(|| bad("`q` holds something that is not a number".into()))?;
    if q.len() != m.n() {
        return Err(bad(format!(
            "`q` has {} values, the robot has n = {}",
            q.len(),
            m.n()
        )));
    }
    if q.iter().any(|x| !x.is_finite()) {
        return Err(bad("`q` holds a value that is not finite".into()));
    }
    if let Some(u) = v.get("u") {
        let u: Option<Vec<f64>> = u
            .as_array()
            .map(|a| a.iter().map(Value::as_f64).collect())
            .unwrap_or(None);
        return match u {
            Some(u) if u.len() == m.ndof() && u.iter().all(|x| x.is_finite()) => Ok((q, u)),
            _ => Err(bad(format!(
                "`u` must hold the {} control inputs as finite numbers",
                m.ndof()
            ))),
        };
    }
    Ok((q, vec![0.0; m.ndof()]))
}

fn dynamics_json(m: &Wmm, q: &[f64], u: &[f64]) -> Value {
    let tree = Tree::whole(m);
    let r = reduced(m, &tree, q, u);
    let rr = operational_inverse_inertia(m, q, &r.a_bar);
    json!({
        "A": matrix(&r.a),
        "A_bar": matrix(&r.a_bar),
        "C_bar_u": r.c_bar_u.as_slice(),
        "g_bar": r.g_bar.as_slice(),
        "R": matrix(&DMatrix::from_fn(3, 3, |i, j| rr[(i, j)])),
    })
}

fn at_json(m: &Wmm, q: &[f64], op: Operational) -> Value {
    json!({
        "operational": op.name(),
        "fk": transform(&m.ee_pose(q)),
        "J": matrix(&m.op_jacobian(q, op)),
        "S": matrix(&m.s(q)),
        "B_bar": matrix(&m.bbar(q, op)),
        "manipulability": m.manipulability(q, op),
        "manipulability_gradient": m.manipulability_gradient(q, op),
    })
}

/// `wmm robot FILE --urdf`: the robot as a URDF ([`wmm_runtime::files::description`]).
pub fn urdf(file: &Path) -> Exit {
    let m = match read_robot(file) {
        Ok(m) => m,
        Err(e) => return e,
    };
    match wmm_runtime::files::description::describe(&m) {
        Ok(d) => crate::exit::write_stdout(&d.urdf),
        Err(why) => {
            eprintln!("error: {}: {why}", file.display());
            Exit::InvalidInput
        }
    }
}

/// The robot file at `file`, read and loaded (its diagnostics printed otherwise).
fn read_robot(file: &Path) -> Result<Wmm, Exit> {
    load::robot(file, &load::read(file)?)
}

pub fn robot(file: &Path, json_out: bool, at: Option<&Path>, op: Op, dynamics: bool) -> Exit {
    let m = match read_robot(file) {
        Ok(m) => m,
        Err(e) => return e,
    };
    let state = match at.map(|p| read_state(p, &m)).transpose() {
        Ok(s) => s,
        Err(e) => return e,
    };
    let op = Operational::from(op);
    if dynamics && state.is_none() {
        eprintln!("error: `--dynamics` needs a state: give `--at STATE.json`");
        return Exit::Usage;
    }
    if json_out {
        let mut v = model_json(&m);
        if let Some((q, u)) = &state {
            v["at"] = at_json(&m, q, op);
            if dynamics {
                for (k, x) in dynamics_json(&m, q, u).as_object().into_iter().flatten() {
                    v["at"][k] = x.clone();
                }
            }
        }
        let mut out = String::new();
        readable_json(&v, 0, &mut out);
        out.push('\n');
        return crate::exit::write_stdout(&out);
    }
    // Written whole at the end: a closed pipe is not an error (exit::write_stdout).
    let mut out = String::new();
    let _ = writeln!(out, "robot {} ({})", m.name, m.campion.name());
    let _ = writeln!(out, "  wheels:");
    for w in &m.wheels {
        let _ = writeln!(
            out,
            "    {:<12} {:<9} l {:.3} m, alpha {:.4} rad, beta {:.4} rad, r {:.3} m{}",
            w.name,
            wheel_kind(w.kind),
            w.l,
            w.alpha,
            w.beta,
            w.r,
            if w.actuated { ", driven" } else { "" }
        );
    }
    let _ = writeln!(
        out,
        "  arm: {} joints ({})",
        m.n_arm(),
        (0..m.n_arm())
            .map(|k| m.arm_joint(k).name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mimics: Vec<String> = (0..m.n_chain())
        .filter(|&j| m.arm.joints[j].mimic.is_some())
        .map(|j| {
            let c = m.coupling(j);
            format!(
                "{} = {} {} {:+}",
                m.arm.joints[j].name,
                c.scale,
                m.arm_joint(c.coord).name,
                c.offset
            )
        })
        .collect();
    if !mimics.is_empty() {
        let _ = writeln!(
            out,
            "  mimic joints (follow a coordinate): {}",
            mimics.join(", ")
        );
    }
    if !m.arm.locked.is_empty() {
        let locked: Vec<String> = m
            .arm
            .locked
            .iter()
            .map(|l| format!("{} ({:.3} kg below)", l.name, l.mass))
            .collect();
        let _ = writeln!(
            out,
            "  locked at zero, off the chain (their links' mass carried by it): {}",
            locked.join(", ")
        );
    }
    let c = &m.collision;
    if c.link_radii.iter().any(|&r| r != c.link_radius) {
        let radii: Vec<String> = c.link_radii.iter().map(|r| format!("{r:.3}")).collect();
        let _ = writeln!(
            out,
            "  link radii, base to tool (m; the URDF's collision shapes): {}",
            radii.join(", ")
        );
    }
    let touching = wmm_runtime::backend::collision::Checker::new(&m, None).touching_at_home();
    if !touching.is_empty() {
        let pairs: Vec<String> = touching.iter().map(|(a, b)| format!("{a} / {b}")).collect();
        let _ = writeln!(
            out,
            "  touching at home, not checked against each other: {}",
            pairs.join(", ")
        );
    }
    let _ = writeln!(
        out,
        "  n {}  ndof {}  delta_mob {}  delta_st {}  delta_man {}",
        m.n(),
        m.ndof(),
        m.delta_mob(),
        m.delta_st(),
        m.delta_man()
    );
    let _ = writeln!(out, "  control inputs: {}", inputs(&m).join(", "));
    let home = m.ee_pose(&m.home);
    let (p, (r, pi, y)) = (home.translation.vector, home.rotation.euler_angles());
    let _ = writeln!(
        out,
        "  tool at home: ({:.4} m, {:.4} m, {:.4} m), roll {:.2} deg, pitch {:.2} deg, yaw {:.2} deg",
        p.x,
        p.y,
        p.z,
        r.to_degrees(),
        pi.to_degrees(),
        y.to_degrees()
    );
    let _ = writeln!(out, "  {}", at_rest(&m));
    let spaces: Vec<String> = Operational::ALL
        .iter()
        .map(|&o| {
            let rank = m.operational_rank(o);
            let mark = if rank >= o.dim() {
                ""
            } else {
                " (cannot: rank "
            };
            if mark.is_empty() {
                o.name().to_string()
            } else {
                format!("{}{mark}{rank} < {})", o.name(), o.dim())
            }
        })
        .collect();
    let _ = writeln!(out, "  operational spaces: {}", spaces.join(", "));
    if let Some((q, u)) = &state {
        let p = m.ee_pose(q).translation.vector;
        let _ = writeln!(out, "  at the given q ({} coordinates):", op.name());
        let _ = writeln!(
            out,
            "    end-effector at ({:.4}, {:.4}, {:.4}) m",
            p.x, p.y, p.z
        );
        let _ = writeln!(out, "    manipulability {:.6}", m.manipulability(q, op));
        let _ = writeln!(out, "    B_bar ={}", m.bbar(q, op));
        if dynamics {
            let tree = Tree::whole(&m);
            let r = reduced(&m, &tree, q, u);
            let _ = writeln!(out, "    A (n × n) ={}", r.a);
            let _ = writeln!(out, "    A_bar (ndof × ndof) ={}", r.a_bar);
            let _ = writeln!(out, "    C_bar_u ={}", r.c_bar_u.transpose());
            let _ = writeln!(out, "    g_bar ={}", r.g_bar.transpose());
            let _ = writeln!(
                out,
                "    R (operational inverse inertia) ={}",
                operational_inverse_inertia(&m, q, &r.a_bar)
            );
        }
    }
    crate::exit::write_stdout(&out)
}

/// JSON for a reader: objects indented, a list of numbers on one line (a matrix one row a
/// line), each number to 15 significant digits (0.30000000000000004 reads 0.3; relative error
/// at most 5e-16, below what the model's values mean).
fn readable_json(v: &Value, indent: usize, out: &mut String) {
    let pad = |n: usize| "  ".repeat(n);
    let numbers = |a: &[Value]| !a.is_empty() && a.iter().all(Value::is_number);
    match v {
        Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_f64() => out.push_str(&short(x)),
            _ => out.push_str(&n.to_string()),
        },
        Value::Array(a) if numbers(a) => {
            out.push('[');
            for (k, x) in a.iter().enumerate() {
                if k > 0 {
                    out.push_str(", ");
                }
                readable_json(x, 0, out);
            }
            out.push(']');
        }
        Value::Array(a) if !a.is_empty() => {
            out.push_str("[\n");
            for (k, x) in a.iter().enumerate() {
                out.push_str(&pad(indent + 1));
                readable_json(x, indent + 1, out);
                out.push_str(if k + 1 < a.len() { ",\n" } else { "\n" });
            }
            out.push_str(&pad(indent));
            out.push(']');
        }
        Value::Object(o) if !o.is_empty() => {
            out.push_str("{\n");
            for (k, (key, x)) in o.iter().enumerate() {
                out.push_str(&pad(indent + 1));
                out.push_str(&Value::String(key.clone()).to_string());
                out.push_str(": ");
                readable_json(x, indent + 1, out);
                out.push_str(if k + 1 < o.len() { ",\n" } else { "\n" });
            }
            out.push_str(&pad(indent));
            out.push('}');
        }
        other => out.push_str(&other.to_string()),
    }
}

/// `x` to 15 significant digits, as short as that allows (a JSON number: finite).
fn short(x: f64) -> String {
    if !x.is_finite() {
        return "null".into();
    }
    let rounded: f64 = format!("{x:.14e}").parse().unwrap_or(x);
    let text = Value::from(rounded).to_string();
    if text.contains(['.', 'e']) || text == "null" {
        text
    } else {
        format!("{text}.0")
    }
}

/// The robot at rest at home: its tip-over margin and the wheels' friction coefficients.
fn at_rest(m: &wmm_runtime::Wmm) -> String {
    use wmm_runtime::dynamics::{Tree, stability};
    let tree = Tree::whole(m);
    let points = stability::contact_points(m, &tree, &m.home);
    let polygon = stability::support_polygon(&points);
    let mu: Vec<String> = m
        .wheels
        .iter()
        .zip(&m.ground.mu)
        .filter_map(|(w, mu)| mu.map(|mu| format!("{} {mu}", w.name)))
        .collect();
    let mu = if mu.is_empty() {
        "no wheel's friction coefficient given (no slip margin)".to_string()
    } else {
        format!("friction: {}", mu.join(", "))
    };
    if polygon.len() < 3 {
        return format!(
            "support: {} points on a line, no support polygon: give the platform's `support` \
             points (docs/robot-format.md); {mu}",
            points.len()
        );
    }
    match stability::margin_at_rest(m, &tree, &m.home).filter(|x| x.is_finite()) {
        Some(margin) => format!(
            "at rest at home: tip-over margin {margin:.4} m (the centre of mass to the support \
             polygon's edges, {} of {} points on its hull); {mu}",
            polygon.len(),
            points.len()
        ),
        None => format!("at rest at home: not pressed on the ground; {mu}"),
    }
}

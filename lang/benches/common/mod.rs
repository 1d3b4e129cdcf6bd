//! The generated mission the check benchmark and the scaling example measure.

/// A mission of about `lines` lines: a header with parameters and constraints, then tasks of
/// eight lines chained in a ring, each with a motion through a via-point, a constraint use and
/// four transitions (one debounced, one compound).
pub fn mission(lines: usize) -> String {
    let mut s = String::from(
        "mission \"generated\" {\n    robot \"robot.ron\"\n    period 10 ms\n    blend 0.4 s\n    \
         slow_down when alpha < 0.2\n    param speed = 0.2 m/s\n    param patience = 40 s\n    \
         constraint limits = joint_limits {\n        activate when margin < 10 deg\n        \
         release when margin > 20 deg\n    }\n    constraint dexterity = manipulability default\n",
    );
    let tasks = lines.saturating_sub(16) / 8;
    for k in 0..tasks {
        let next = if k + 1 == tasks {
            "finish".to_string()
        } else {
            format!("t{}", k + 1)
        };
        let (x, y) = ((k % 17) as f64 * 0.1, (k % 13) as f64 * 0.1);
        s.push_str(&format!(
            "    task t{k} {{ // step {k}\n        move to ({x:.1} m, {y:.1} m) via ({y:.1} m, {x:.1} m) \
             trapezoid(vmax speed, amax 0.2 m/s2)\n        use limits\n        on done -> {next}\n        \
             on error < 2 mm and not manipulability < 0.01 for 200 ms -> {next}\n        \
             on manipulability < 0.001 -> abort\n        on elapsed > patience -> abort\n    }}\n"
        ));
    }
    s.push_str("    final finish\n    final abort failure\n}\n");
    s
}

/// A mission of about `lines` lines with one error on nearly every line: tasks of eight lines
/// whose six statements are each wrong in their own way (a misspelt keyword, `=>` for `->`, a
/// `use` without a name, an unknown unit, an extra argument, a target that does not exist), so
/// that parse recovery, the checks and the diagnostics' bound are all exercised.
#[allow(dead_code)] // not every user of this module measures the bad case
pub fn mission_with_errors(lines: usize) -> String {
    let mut s =
        String::from("mission \"generated_bad\" {\n    robot \"robot.ron\"\n    period 10 ms\n");
    let tasks = lines.saturating_sub(6) / 8;
    for k in 0..tasks {
        let next = if k + 1 == tasks {
            "finish".to_string()
        } else {
            format!("t{}", k + 1)
        };
        s.push_str(&format!(
            "    task t{k} {{\n        mvoe to (1.0 m, 0.5 m)\n        on done => {next}\n        \
             use\n        on elapsed > 3 parsecs -> abort\n        hold 3 s\n        \
             on error < 2 mm -> nowhere{k}\n    }}\n"
        ));
    }
    s.push_str("    final finish\n    final abort failure\n}\n");
    s
}

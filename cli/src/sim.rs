//! `wmm sim serve MISSION`: the built-in simulator of a mission's robot, in its scene, behind
//! wmm's robot protocol (docs/protocol.md), so that `wmm run --backend tcp://…` exercises the
//! path a real robot takes.

use std::{net::TcpListener, path::Path, time::Duration};

use wmm_runtime::backend::remote::{self, Faults, RobotInfo, ServeConfig, SignalStep};

use crate::{exit::Exit, load, run};

/// A fault `--fault` injects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    Nan(u64),
    Stale(u64),
    Range(u64),
    Late(u64),
    Drop(u64),
}

/// `KIND@N`.
pub fn parse_fault(text: &str) -> Result<Fault, String> {
    let hint = "write `nan@N`, `stale@N`, `range@N`, `late@N` or `drop@N`, N the command's number";
    let (kind, at) = text
        .split_once('@')
        .ok_or_else(|| format!("`{text}` is not KIND@N: {hint}"))?;
    let at: u64 = at
        .trim()
        .parse()
        .map_err(|_| format!("`{at}` in `{text}` is not a command number: {hint}"))?;
    Ok(match kind.trim() {
        "nan" => Fault::Nan(at),
        "stale" => Fault::Stale(at),
        "range" => Fault::Range(at),
        "late" => Fault::Late(at),
        "drop" => Fault::Drop(at),
        other => return Err(format!("unknown fault `{other}`: {hint}")),
    })
}

/// `NAME=VALUE@T`: the signal takes the value from T s of the robot's clock on.
pub fn parse_signal(text: &str) -> Result<SignalStep, String> {
    let hint = "write NAME=VALUE@T, e.g. `--signal deadman=0@2.5` (0 from 2.5 s on)";
    let (name, rest) = text
        .split_once('=')
        .ok_or_else(|| format!("`{text}` is not NAME=VALUE@T: {hint}"))?;
    let (value, at) = rest.split_once('@').unwrap_or((rest, "0"));
    let number = |s: &str| {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("`{s}` in `{text}` is not a number: {hint}"))
    };
    if name.trim().is_empty() {
        return Err(format!("`{text}` names no signal: {hint}"));
    }
    Ok(SignalStep {
        name: name.trim().to_string(),
        value: number(value)?,
        from_s: number(at)?,
    })
}

fn faults(list: &[Fault]) -> Faults {
    let mut f = Faults::default();
    for fault in list {
        match *fault {
            Fault::Nan(n) => f.nan_at = Some(n),
            Fault::Stale(n) => f.stale_at = Some(n),
            Fault::Range(n) => f.out_of_range_at = Some(n),
            Fault::Late(n) => f.late_at = Some((n, Duration::from_millis(500))),
            Fault::Drop(n) => f.drop_at = Some(n),
        }
    }
    f
}

pub fn serve(
    file: &Path,
    port: u16,
    once: bool,
    watchdog_ms: f64,
    fault: &[Fault],
    signals: &[SignalStep],
    limits: &run::Limits,
) -> Exit {
    let l = match load::load(file, &limits.set) {
        Ok(l) => l,
        Err(exit) => return exit,
    };
    if !(watchdog_ms > 0.0 && watchdog_ms.is_finite()) {
        eprintln!("error: `--watchdog {watchdog_ms}` must be a positive number of milliseconds");
        return Exit::Usage;
    }
    let listener = match TcpListener::bind(("127.0.0.1", port)) {
        Ok(l) => l,
        Err(e) => {
            eprintln!(
                "error: cannot listen on 127.0.0.1:{port}: {e}\n  help: choose another `--port` (0 picks a free one)"
            );
            return Exit::Io;
        }
    };
    let address = match listener.local_addr() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::Io;
        }
    };
    let config = ServeConfig {
        watchdog_s: watchdog_ms / 1e3,
        faults: faults(fault),
        signals: signals.to_vec(),
    };
    if let Some(s) = signals
        .iter()
        .find(|s| !l.model.sensors.signals.contains(&s.name))
    {
        eprintln!(
            "error: the robot `{}` has no signal `{}`\n  help: its robot file declares {}",
            l.model.name,
            s.name,
            if l.model.sensors.signals.is_empty() {
                "none (`sensors: Sensors(signals: [\"NAME\"])`)".to_string()
            } else {
                l.model.sensors.signals.join(", ")
            }
        );
        return Exit::Usage;
    }
    let info = RobotInfo::of(&l.model);
    // The address on standard output, alone on its line, for scripts.
    if crate::exit::write_stdout(&format!("tcp://{address}\n")) != Exit::Success {
        return Exit::Io;
    }
    eprintln!(
        "serving `{}` ({}) on tcp://{address}; watchdog {watchdog_ms} ms",
        l.model.name,
        file.display()
    );
    // One robot, one controlling session: while it lasts, another client is told `busy` at
    // once (an acceptor thread answers it); a client that never says hello is dropped after
    // the handshake deadline (remote::HANDSHAKE).
    let busy = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let (tx, rx) = std::sync::mpsc::channel::<std::net::TcpStream>();
    let acceptor_busy = std::sync::Arc::clone(&busy);
    std::thread::spawn(move || {
        use std::sync::atomic::Ordering;
        for stream in listener.incoming() {
            let mut stream = match stream {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: accepting a client: {e}");
                    continue;
                }
            };
            if acceptor_busy
                .compare_exchange(false, true, Ordering::AcqRel, Ordering::Acquire)
                .is_ok()
            {
                if tx.send(stream).is_err() {
                    return;
                }
            } else {
                let _ = stream.set_write_timeout(Some(std::time::Duration::from_millis(200)));
                let _ = remote::send(
                    &mut stream,
                    &remote::Message::Error {
                        reason: "busy: the robot is serving another client; try again when its session ends".into(),
                    },
                );
            }
        }
    });
    for stream in rx {
        let peer = stream
            .peer_addr()
            .map_or("?".to_string(), |a| a.to_string());
        let _ = stream.set_nodelay(true);
        // Every session starts from the robot's home, as `wmm run` does.
        let mut robot = run::simulator(&l, limits);
        let report = remote::serve(stream, robot.as_mut(), &info, &config);
        eprintln!(
            "{peer}: {} cycles; {}; robot {}",
            report.cycles,
            report.end,
            if report.stopped {
                "stopped"
            } else {
                "not stopped"
            }
        );
        if once {
            break;
        }
        busy.store(false, std::sync::atomic::Ordering::Release);
    }
    Exit::Success
}

/// `wmm sim serve FILE --ros2 URL [--real-time]`: the simulator as a ROS 2 robot
/// (docs/ros2.md), one session: it ends 2 s after the last command (or 60 s with none).
pub fn serve_ros2(
    file: &Path,
    url: &str,
    pace: wmm_runtime::backend::ros2::Pace,
    signals: &[SignalStep],
    limits: &run::Limits,
) -> Exit {
    let l = match load::load(file, &limits.set) {
        Ok(l) => l,
        Err(exit) => return exit,
    };
    let endpoint = match wmm_runtime::backend::ros2::graph::parse_url(url) {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::Usage;
        }
    };
    let mapping = match run::ros2_mapping(&endpoint) {
        Ok(m) => m,
        Err(exit) => return exit,
    };
    if !signals.is_empty() {
        eprintln!(
            "error: `--signal` scripts signals of the TCP server only\n  help: over ROS 2, publish the signal on its topic (docs/ros2.md)"
        );
        return Exit::Usage;
    }
    let config = wmm_runtime::backend::ros2::ServeRos2 {
        period_s: l.mission.period_s,
        signals: wmm_runtime::run::support::signal_names(&l.mission),
        idle_end: Duration::from_secs(2),
        wait: Duration::from_secs(60),
        pace,
    };
    let mut robot = run::simulator(&l, limits);
    // The address on standard output, alone on its line, for scripts.
    if crate::exit::write_stdout(&format!("{url}\n")) != Exit::Success {
        return Exit::Io;
    }
    eprintln!(
        "serving `{}` ({}) over ROS 2 at {url}",
        l.model.name,
        file.display()
    );
    match wmm_runtime::backend::ros2::serve(robot.as_mut(), &l.model, &endpoint, &mapping, &config)
    {
        Ok(report) => {
            eprintln!(
                "{} cycles; {} messages refused; {} periods stopped by the watchdog",
                report.cycles,
                report.refused.len(),
                report.watchdog_periods
            );
            for r in report.refused.iter().take(5) {
                eprintln!("  refused: {r}");
            }
            Exit::Success
        }
        Err(e) => {
            eprintln!("error: {e}");
            Exit::Io
        }
    }
}

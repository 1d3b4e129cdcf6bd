//! On/off conditions reported by their changes: the pseudo-inverse's damping, saturation of
//! the actuator limits, the velocity adaptation's slow-down, the steering's singular episodes
//! (`control::steering`).

/// A condition that is reported when it turns on and when it turns off, never while it holds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Edge {
    on: bool,
}

impl Edge {
    /// Whether the condition holds (as last reported).
    pub fn is_on(&self) -> bool {
        self.on
    }

    /// Takes this tick's value of the condition; `Some(value)` when it changed.
    pub fn update(&mut self, on: bool) -> Option<bool> {
        (on != self.on).then(|| {
            self.on = on;
            on
        })
    }

    /// With hysteresis: turns on when `on` holds, off when `off` holds, and keeps its value
    /// between; `Some(value)` when it changed.
    pub fn update_between(&mut self, on: bool, off: bool) -> Option<bool> {
        if self.on { off } else { on }.then(|| {
            self.on = !self.on;
            self.on
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_edge_reports_changes_only() {
        let mut e = Edge::default();
        let got: Vec<_> = [false, true, true, false, false, true]
            .into_iter()
            .map(|v| e.update(v))
            .collect();
        assert_eq!(got, [None, Some(true), None, Some(false), None, Some(true)]);
        assert!(e.is_on());
    }

    #[test]
    fn with_hysteresis_it_holds_between_the_thresholds() {
        // On below 0.9, off at 1.0 or more.
        let mut e = Edge::default();
        let got: Vec<_> = [1.0, 0.95, 0.85, 0.95, 0.99, 1.0, 0.95]
            .into_iter()
            .map(|x: f64| e.update_between(x < 0.9, x >= 1.0))
            .collect();
        assert_eq!(got, [None, None, Some(true), None, None, Some(false), None]);
    }
}

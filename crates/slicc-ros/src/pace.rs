//! The task's rate in the odometry's own time: a free-running policy node decides once an
//! odometry stamp reaches the next step of a grid of `dt`, so it plays one action per step,
//! as the policy learned, in phase with the odometry and at 10 Hz on average whatever the
//! driver's rate (a 25 Hz driver's samples give decisions 80 to 120 ms apart).

/// The grid of decision times, in stamp nanoseconds.
#[derive(Debug, Clone, Copy)]
pub struct StepPacer {
    step: i64,
    grid: Option<i64>,
}

impl StepPacer {
    /// A grid of `dt` seconds, not yet placed (the first stamp places it).
    pub fn new(dt: f64) -> Self {
        Self {
            step: (dt * 1e9).round() as i64,
            grid: None,
        }
    }

    /// Whether odometry stamped `stamp` (ns) is due a decision: it reaches the next grid
    /// point (less a tenth of a step, as stamps jitter), or it is more than two steps back
    /// (a restarted driver or simulator).
    pub fn due(&self, stamp: i64) -> bool {
        match self.grid {
            None => true,
            Some(g) => stamp < g - 2 * self.step || stamp >= g + self.step - self.step / 10,
        }
    }

    /// A decision was made on `stamp`: the grid moves one step while the odometry keeps up,
    /// and restarts from the stamp after a gap of two steps or a restart.
    pub fn decided(&mut self, stamp: i64) {
        self.grid = Some(match self.grid {
            Some(g) if stamp >= g && stamp - g < 2 * self.step => g + self.step,
            _ => stamp,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;

    /// The stamps decided on, of odometry every `period` ms (plus `jitter(k)`) for `n`.
    fn decisions(period: i64, n: i64, jitter: impl Fn(i64) -> i64) -> Vec<i64> {
        let mut pacer = StepPacer::new(0.1);
        let mut out = Vec::new();
        for k in 0..n {
            let stamp = k * period * MS + jitter(k) * MS;
            if pacer.due(stamp) {
                pacer.decided(stamp);
                out.push(stamp / MS);
            }
        }
        out
    }

    #[test]
    fn the_bridge_steps_are_each_decided_on() {
        assert_eq!(decisions(100, 5, |_| 0), vec![0, 100, 200, 300, 400]);
        // Jitter of a few ms keeps every step.
        assert_eq!(
            decisions(100, 5, |k| [0, 3, -4, 2, -3][k as usize]).len(),
            5
        );
    }

    #[test]
    fn a_faster_driver_gives_ten_hertz_on_average() {
        assert_eq!(decisions(40, 11, |_| 0), vec![0, 120, 200, 320, 400]);
        // 30 Hz: 34 ms; 300 decisions over 30 s.
        let d = decisions(34, 900, |_| 0);
        assert!(
            (d.len() as i64 - 306).abs() <= 1,
            "{} decisions in 30.6 s",
            d.len()
        );
    }

    #[test]
    fn a_stamp_standing_still_or_a_little_back_is_not_due_but_a_restart_is() {
        let mut pacer = StepPacer::new(0.1);
        pacer.decided(5_000 * MS);
        assert!(!pacer.due(5_000 * MS), "the same stamp again");
        assert!(!pacer.due(4_950 * MS), "reordered");
        assert!(pacer.due(0), "a restart");
        pacer.decided(0);
        assert!(pacer.due(100 * MS));
    }
}

//! Contact-loss supervision of a hybrid step, on every tick of every phase: settle and
//! ramp, the path or the hold, and the tail after it. A surface that disappears while the
//! force loop presses lets the tool accelerate into the void, so the watch may not wait
//! for the path to start; a step that begins in the air may not search for its surface
//! further than a guarded approach would (docs/errors.md, E060: the lunge bound).

use super::LOSS_DEBOUNCE;

/// How far a hybrid step that began out of contact may drive the tool along its
/// force-controlled axes before touching anything, m: as far as a guarded approach may
/// overtravel its surface ([`super::guard::APPROACH_OVERTRAVEL`]).
pub(super) const SEARCH_TRAVEL: f64 = super::guard::APPROACH_OVERTRAVEL;

/// Whether the contact has been missing long enough to count as lost.
pub(super) struct LossWatch {
    /// Watching: the step began pressed on the part (the step before it left the tool in
    /// contact), or the tool has touched the part during the step.
    armed: bool,
    /// How long the contact has been missing, s.
    lost_for: f64,
    /// Loss events so far.
    losses: u64,
}

impl LossWatch {
    /// A watch for a step that begins pressed on the part (`pressed`) or in the air.
    pub(super) fn new(pressed: bool) -> Self {
        LossWatch {
            armed: pressed,
            lost_for: 0.0,
            losses: 0,
        }
    }

    /// The watch is on: the step began pressed, or the tool has touched during it.
    pub(super) fn armed(&self) -> bool {
        self.armed
    }

    /// A loss found another way (the tool falling off the part): counted, and the debounce
    /// starts afresh.
    pub(super) fn lost(&mut self) {
        self.losses += 1;
        self.lost_for = 0.0;
    }

    /// One tick: whether the tool touches the part now, and how far (m) it has moved along
    /// the force-controlled axes since the step began. Returns the count of losses so far
    /// on the tick a loss event happens: the contact missing for [`LOSS_DEBOUNCE`] once
    /// armed, or, never touched, the tool gone [`SEARCH_TRAVEL`] without finding a surface.
    pub(super) fn tick(&mut self, touching: bool, dt: f64, travelled: f64) -> Option<u64> {
        if touching {
            self.armed = true;
            self.lost_for = 0.0;
            return None;
        }
        if !self.armed {
            if travelled <= SEARCH_TRAVEL {
                return None;
            }
            // Searching no further: from now on, a missing contact is a lost one.
            self.armed = true;
            self.lost_for = LOSS_DEBOUNCE - dt;
        }
        self.lost_for += dt;
        if (self.lost_for - LOSS_DEBOUNCE).abs() >= dt / 2.0 {
            return None;
        }
        self.losses += 1;
        Some(self.losses)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loss_is_counted_once_after_the_debounce_and_only_once_armed() {
        let dt = 1e-3;
        let mut air = LossWatch::new(false);
        assert!(
            (0..200).all(|_| air.tick(false, dt, 0.0).is_none()),
            "never touched, not moved: nothing to lose"
        );
        let mut w = LossWatch::new(true);
        let fired: Vec<usize> = (0..200).filter(|_| w.tick(false, dt, 0.0).is_some()).collect();
        assert_eq!(fired.len(), 1);
        assert_eq!(air.tick(true, dt, 0.0), None);
        let at = (1..200).find(|_| air.tick(false, dt, 0.0).is_some());
        assert_eq!(at, Some((LOSS_DEBOUNCE / dt).round() as usize));
    }

    #[test]
    fn a_step_in_the_air_searches_no_further_than_an_approach_overtravels() {
        let dt = 1e-3;
        let mut w = LossWatch::new(false);
        let travel = |k: usize| (k as f64 + 0.5) * 1e-4;
        let at = (1..1000).find(|&k| w.tick(false, dt, travel(k)).is_some());
        assert_eq!(at, Some((SEARCH_TRAVEL / 1e-4).round() as usize));
        // Touching within the search distance arms the ordinary watch instead.
        let mut w = LossWatch::new(false);
        assert_eq!(w.tick(true, dt, 0.01), None);
        assert!((0..49).all(|_| w.tick(false, dt, 0.01).is_none()));
        assert_eq!(w.tick(false, dt, 0.01), Some(1));
    }
}

//! `undo` without replaying the session: before each command the session keeps a copy of
//! its state, and `undo` puts the copy back.
//!
//! A snapshot holds what a command can change: the simulated world (rapier's sets, the
//! sensor and its noise generator: [`crate::sim::World`]'s `Clone`), the runtime's state
//! between commands ([`Held`]), the steps of the plan executed, the steps run on the arm,
//! and the note of an earlier stopped command. The session after an `undo` is then, bit
//! for bit, the session that never ran the undone command (tests/repl_undo.rs), and an
//! `undo` costs one copy, whatever the session's length.
//!
//! Two lists grow with the session and are not copied: the step reports ([`Held`]) and the
//! steps run ([`TeachSession::ran`]). Both only grow while the arm lives, so a snapshot
//! keeps their lengths and an `undo` truncates them; when a replay rebuilds the arm (a new
//! workpiece, a `friction` declaration), the old arm's lists are kept aside ([`Retired`])
//! for as long as a snapshot of that arm is.
//!
//! The memory is bounded: at most [`UNDO_SNAPSHOTS`] snapshots (the last commands). An
//! `undo` past them replays the session from the start, as every `undo` did before.

use super::{Arm, TeachSession};
use crate::plan::Step;
use crate::runtime::teach::Held;
use crate::runtime::StepReport;
use crate::sim::World;
use std::collections::{BTreeMap, VecDeque};

/// Commands whose state `undo` keeps (docs/errors.md, table of limits). A snapshot of the
/// whiteboard is about 60 kB (64 of them: +3.8 MB resident, docs/repl.md).
pub const UNDO_SNAPSHOTS: usize = 64;

/// The session before one command.
pub(super) struct Snapshot {
    /// The script's entries before the command (the command is entry `entries`).
    entries: usize,
    executed: usize,
    world: World,
    /// Without its reports: their count is `reports`.
    held: Held,
    reports: usize,
    ran: usize,
    /// Which arm (a replay builds a new one).
    arm: u64,
    stopped: Option<String>,
}

/// What [`TeachSession::restore`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Restored {
    Done,
    /// No snapshot of that command is kept (it is older than the last [`UNDO_SNAPSHOTS`]).
    NotKept,
    /// The snapshot is not of the state wanted (steps of a loaded script ran since).
    Unsuited,
}

/// An arm a replay replaced: its reports and steps run, while a snapshot names it.
struct Retired {
    reports: Vec<StepReport>,
    ran: Vec<Step>,
}

/// The snapshots, oldest first, and the arms they name.
#[derive(Default)]
pub(super) struct History {
    snapshots: VecDeque<Snapshot>,
    retired: BTreeMap<u64, Retired>,
    /// The arm the session runs on now, and the number the next one gets (never reused).
    arm: u64,
    next_arm: u64,
}

impl History {
    /// Snapshots kept.
    pub(super) fn len(&self) -> usize {
        self.snapshots.len()
    }

    fn push(&mut self, s: Snapshot) {
        self.snapshots.push_back(s);
        while self.snapshots.len() > UNDO_SNAPSHOTS {
            self.snapshots.pop_front();
        }
        self.prune();
    }

    /// Drop the arms no snapshot names any more.
    fn prune(&mut self) {
        let oldest = self.snapshots.front().map_or(self.arm, |s| s.arm);
        self.retired.retain(|arm, _| *arm >= oldest);
    }

    /// Forget the snapshot taken before entry `entry` (its command is undone without it).
    pub(super) fn forget(&mut self, entry: usize) {
        drop(self.take(entry));
    }

    /// The snapshot taken before entry `entry`, if it is still kept (newer ones, of
    /// commands already undone, are dropped).
    fn take(&mut self, entry: usize) -> Option<Snapshot> {
        while self.snapshots.back().is_some_and(|s| s.entries > entry) {
            self.snapshots.pop_back();
        }
        let found = self.snapshots.back().is_some_and(|s| s.entries == entry);
        let s = if found { self.snapshots.pop_back() } else { None };
        self.prune();
        s
    }
}

impl TeachSession {
    /// The session's state now, to put back if the command about to run is undone.
    pub(super) fn snapshot(&mut self) -> Option<Snapshot> {
        let arm = self.arm.as_mut()?;
        let reports = arm.held.take_reports();
        let held = arm.held.clone();
        let count = reports.len();
        arm.held.set_reports(reports);
        Some(Snapshot {
            entries: self.entries.len(),
            executed: self.executed,
            world: arm.world.clone(),
            held,
            reports: count,
            ran: self.ran.len(),
            arm: self.history.arm,
            stopped: self.stopped.clone(),
        })
    }

    /// Keep `snapshot`: the command it was taken before is now in the script.
    pub(super) fn keep(&mut self, snapshot: Option<Snapshot>) {
        if let Some(s) = snapshot {
            self.history.push(s);
        }
    }

    /// A replay replaced the arm: keep the old one's lists while a snapshot names it.
    pub(super) fn retire(&mut self, old: Option<Arm>, ran: Vec<Step>) {
        let named = self.history.snapshots.iter().any(|s| s.arm == self.history.arm);
        if let (true, Some(mut old)) = (named, old) {
            let retired = Retired {
                reports: old.held.take_reports(),
                ran,
            };
            self.history.retired.insert(self.history.arm, retired);
        }
        self.history.next_arm += 1;
        self.history.arm = self.history.next_arm;
    }

    /// Put back the state from before entry `entry` when it is kept and it has executed
    /// `executed` steps; otherwise the session stays as it is.
    pub(super) fn restore(&mut self, entry: usize, executed: usize) -> Restored {
        let Some(s) = self.history.take(entry) else {
            return Restored::NotKept;
        };
        if s.executed != executed {
            return Restored::Unsuited;
        }
        let (mut reports, mut ran) = if s.arm == self.history.arm {
            let reports = self.arm.as_mut().map(|a| a.held.take_reports()).unwrap_or_default();
            (reports, std::mem::take(&mut self.ran))
        } else {
            match self.history.retired.remove(&s.arm) {
                Some(r) => (r.reports, r.ran),
                None => return Restored::NotKept,
            }
        };
        reports.truncate(s.reports);
        ran.truncate(s.ran);
        let mut held = s.held;
        held.set_reports(reports);
        self.arm = Some(Arm { world: s.world, held });
        self.logged_steps = ran.len();
        self.ran = ran;
        self.executed = s.executed;
        self.stopped = s.stopped;
        self.history.arm = s.arm;
        // The arms after it are gone with the commands undone.
        self.history.retired.retain(|arm, _| *arm < s.arm);
        self.history.prune();
        Restored::Done
    }
}

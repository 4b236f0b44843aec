//! The teaching session: the script taught so far and the simulated arm it has run on.
//!
//! The session keeps the script as text (the scene's declarations, then every taught pose,
//! declaration and executed command in the order given) and the plan compiled from it.
//! A statement typed at the prompt is appended to that text and the whole is compiled
//! again by `plan::compile`, exactly as `tactus run` compiles a file; the plan's new steps
//! are then executed by `runtime::Session` on the live arm, which the session suspends
//! ([`crate::runtime::teach::Held`]) between commands. When a statement changes what has
//! already run (a new workpiece, a `friction` declaration), the arm is rebuilt and the
//! session replayed from the start, so that the arm is always where the script leaves it:
//! what `save` writes runs exactly as the session ran. `undo` does not replay: it puts back
//! the state kept from before the command ([`history`]).
//!
//! Between commands the arm is held where the last command left it: on a terminal (or
//! with `--hold-between-commands`) the simulation goes on at the wall clock's pace while
//! the prompt waits ([`TeachSession::hold_idle`]); fed from a pipe it is paused, so that a
//! transcript is the same at every run.

mod history;

use super::transcript::Transcript;
pub use super::view::{Synthesis, View};
use crate::diag::SourceFile;
use crate::log::{live::Pacer, LogOptions, RunLog};
use crate::plan::{self, Loader, Plan};
use crate::runtime::teach::Held;
use crate::runtime::{Fanout, Recorder, RunOptions, RunSummary, Session, Stop, StopReason};
use crate::sim::World;
use history::Restored;
pub use history::UNDO_SNAPSHOTS;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// What a line of the session's script is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EntryKind {
    /// The scene's declarations (the bundled default or a script's).
    Scene,
    /// A script loaded to step through.
    Loaded,
    /// A pose recorded by `teach`.
    Taught,
    /// A statement typed at the prompt (a jog is one: the move it runs as).
    Typed,
}

#[derive(Clone, Debug)]
pub struct Entry {
    pub kind: EntryKind,
    pub text: String,
}

/// Where the scene's files come from, and so where `save` must point the robot's URDF.
pub enum SceneSource {
    /// The bundled whiteboard (its URDF is inside the binary).
    Bundled,
    /// A script on disk: its folder.
    File { script: PathBuf, dir: PathBuf },
}

/// How the session runs the arm and whom it tells.
#[derive(Clone, Copy, Default)]
pub struct SessionOptions {
    pub run: RunOptions,
    /// Set by Ctrl-C: the running command stops at the next tick ("interrupted").
    pub interrupt: Option<&'static AtomicBool>,
    /// Hold every command to the wall clock (to watch it live).
    pub realtime: bool,
    /// Keep the arm simulated (holding, at the wall clock's pace) while the prompt waits.
    pub hold_between: bool,
    /// Set by SIGTERM: the running command stops (as [`Self::interrupt`] does) and the
    /// session ends.
    pub terminate: Option<&'static AtomicBool>,
}

/// The arm between two commands.
struct Arm {
    world: World,
    held: Held,
}

pub struct TeachSession {
    pub entries: Vec<Entry>,
    pub scene: SceneSource,
    /// The plan of `entries`.
    pub plan: Plan,
    arm: Option<Arm>,
    /// Steps of `plan` executed so far (fewer than all while stepping a loaded script).
    pub executed: usize,
    pub breakpoints: BTreeSet<usize>,
    pub options: SessionOptions,
    /// The live view (`--live`) and the MCAP file of `log start`.
    pub live: Option<RunLog>,
    pub log: Option<(PathBuf, RunLog)>,
    /// Every step run on the arm since it was built, in order (stopped ones too): the
    /// runtime numbers steps by it, so the plan a log carries is this list.
    ran: Vec<plan::Step>,
    /// Steps of `ran` (and ahead of it) the open log's latest `/plan` holds.
    logged_steps: usize,
    /// The first line of a command that stopped after moving the arm (or `hold` for a stop
    /// while holding) since the arm was last built from the script: from then on the arm is
    /// not where the script leaves it, and `save` must not promise that the file runs as
    /// the session did. A replay from the start clears it.
    pub stopped: Option<String>,
    /// What the session has cost so far ([`Work`]).
    work: Work,
    /// The state before each of the last commands, for `undo`.
    history: history::History,
}

/// The work a session has done, counted (never timed) so that tests can bound it: the
/// ticks simulated on the arm, however they came (a command, a replay, a hold between
/// commands), and the bytes of script text compiled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Work {
    pub ticks: u64,
    pub compiled_bytes: u64,
}

/// The scene of `tactus repl` without a script: the bundled whiteboard's declarations
/// (robot, eraser, board frame and workpiece, friction, the poses `home` and `start`), with
/// the arm starting at `home`.
pub fn bundled_scene() -> String {
    let source = SourceFile::new(crate::bundled::WIPE_WHITEBOARD_NAME, crate::bundled::WIPE_WHITEBOARD);
    let (program, _) = crate::syntax::parse(&source);
    let mut text = String::from("// Scene: the bundled whiteboard (programs/wipe_whiteboard.tact), arm at `home`.\n");
    for item in program.items.iter().filter(|i| is_declaration(&i.kind)) {
        text.push_str(source.slice(item.span));
        text.push('\n');
    }
    text.push_str("start home");
    text
}

fn is_declaration(kind: &crate::syntax::ast::ItemKind) -> bool {
    use crate::syntax::ast::ItemKind::*;
    matches!(
        kind,
        Task(_) | Robot(_) | Tool(_) | Frame(_) | Workpiece(_) | Friction(_) | Pose(_) | Start(_)
    )
}

/// A script's text as the session runs it: entries one per line group.
fn script_text(entries: &[Entry]) -> String {
    let texts: Vec<&str> = entries.iter().map(|e| e.text.as_str()).collect();
    texts.join("\n")
}

impl TeachSession {
    /// A session on `scene` (compiled with `loader`); `kind` is [`EntryKind::Scene`] for a
    /// scene to teach in, [`EntryKind::Loaded`] for a script to step through.
    pub fn open(
        text: String,
        kind: EntryKind,
        scene: SceneSource,
        options: SessionOptions,
        t: &mut Transcript,
    ) -> Option<TeachSession> {
        let entries = vec![Entry { kind, text }];
        let source = SourceFile::new(source_name(&scene, &entries), script_text(&entries));
        let (plan, diags) = plan::compile(&source, loader(&scene).as_ref());
        t.diagnostics(&diags, &source);
        let plan = plan?;
        let arm = match fresh_arm(&plan, options.run) {
            Ok(a) => a,
            Err(e) => {
                t.line(format!("error: the simulated arm cannot be built: {e}"));
                return None;
            }
        };
        Some(TeachSession {
            entries,
            scene,
            plan,
            arm: Some(arm),
            executed: 0,
            ran: Vec::new(),
            logged_steps: 0,
            breakpoints: BTreeSet::new(),
            options,
            live: None,
            log: None,
            stopped: None,
            work: Work {
                ticks: 0,
                compiled_bytes: source.text.len() as u64,
            },
            history: history::History::default(),
        })
    }

    /// What the session has cost so far.
    pub fn work(&self) -> Work {
        self.work
    }

    /// Commands `undo` can take back without replaying (at most [`UNDO_SNAPSHOTS`]).
    pub fn undo_depth(&self) -> usize {
        self.history.len()
    }

    /// Compile `source` with the scene's loader, counting its bytes.
    fn compile(&mut self, source: &SourceFile) -> (Option<Plan>, Vec<crate::diag::Diagnostic>) {
        self.work.compiled_bytes += source.text.len() as u64;
        plan::compile(source, loader(&self.scene).as_ref())
    }

    pub fn text(&self) -> String {
        script_text(&self.entries)
    }

    /// The session's script as a source file, under the name diagnostics show.
    pub fn source(&self) -> SourceFile {
        SourceFile::new(source_name(&self.scene, &self.entries), self.text())
    }

    /// Steps of a loaded script not run yet.
    pub fn pending(&self) -> usize {
        self.plan.steps.len() - self.executed
    }

    /// Read the arm (and the runtime's view of it) without moving it.
    pub fn inspect<R>(&mut self, f: impl FnOnce(&Session<'_, World>) -> R) -> Option<R> {
        let arm = self.arm.take()?;
        let s = Session::resume(&self.plan, arm.world, arm.held, self.options.run);
        let out = f(&s);
        let (world, held) = s.suspend();
        self.arm = Some(Arm { world, held });
        Some(out)
    }

    /// Simulated time on the arm, s.
    pub fn time(&mut self) -> f64 {
        self.inspect(|s| crate::plant::Plant::time(s.plant())).unwrap_or(0.0)
    }

    /// The arm's joint positions now.
    pub fn q(&mut self) -> Vec<f64> {
        let dof = self.plan.robot.model.dof();
        self.inspect(|s| crate::plant::Plant::reading(s.plant()).q.as_slice()[..dof].to_vec())
            .unwrap_or_default()
    }

    /// Append `text` (kind `kind`) to the script, compile, and run what it adds. The
    /// statement is kept when it compiles and what it runs ends without a protective stop.
    pub fn statement(&mut self, text: &str, kind: EntryKind, t: &mut Transcript) -> bool {
        self.statement_for(text, kind, None, t)
    }

    /// [`Self::statement`] for a statement the REPL wrote for a typed command
    /// (`synthesis`): every diagnostic is shown against the typed line ([`View`]).
    pub fn synthesized(&mut self, text: &str, kind: EntryKind, synthesis: &Synthesis<'_>, t: &mut Transcript) -> bool {
        self.statement_for(text, kind, Some(synthesis), t)
    }

    fn statement_for(
        &mut self,
        text: &str,
        kind: EntryKind,
        synthesis: Option<&Synthesis<'_>>,
        t: &mut Transcript,
    ) -> bool {
        let mut entries = self.entries.clone();
        entries.push(Entry {
            kind,
            text: text.trim().to_string(),
        });
        let name = source_name(&self.scene, &entries);
        let source = SourceFile::new(name.clone(), script_text(&entries));
        let view = match synthesis {
            Some(s) => View::synthesized(name, &self.text(), s),
            None => View::plain(source.clone()),
        };
        let (plan, diags) = self.compile(&source);
        // Warnings about what is already in the script were shown when it was typed.
        let typed_from = self.text().len() + 1;
        let diags: Vec<_> = diags
            .into_iter()
            .filter(|d| d.is_error() || d.span.start >= typed_from)
            .collect();
        view.show(t, &diags);
        let Some(plan) = plan else {
            return false;
        };
        let adds = plan.steps.len() > self.plan.steps.len();
        if adds && self.pending() > 0 {
            t.line(format!(
                "refused: the loaded script has {} step{} to go; `next` or `continue` first (a command typed now would run after them)",
                self.pending(),
                plural(self.pending())
            ));
            return false;
        }
        let target = if self.pending() > 0 {
            self.executed.min(plan.steps.len())
        } else {
            plan.steps.len()
        };
        let snapshot = self.snapshot();
        if self.unchanged_prefix(&plan) {
            let from = self.executed;
            if self.run_steps(&plan, from..target, &view, t).is_err() {
                self.stopped.get_or_insert_with(|| first_line(text.trim()).to_string());
                t.line("not recorded: the command stopped; the arm rests where it stopped, and `save` leaves the command out");
                return false;
            }
        } else if !self.replay(&plan, target, &view, t) {
            return false;
        }
        self.keep(snapshot);
        self.entries = entries;
        self.plan = plan;
        self.executed = target;
        true
    }

    /// Remove the last taught pose or typed statement. When it had moved the arm, the arm
    /// is put back as it was before it ([`history`]), or, past the snapshots kept, the
    /// session is replayed from the start.
    pub fn undo(&mut self, t: &mut Transcript) {
        let Some(last) = self
            .entries
            .last()
            .filter(|e| matches!(e.kind, EntryKind::Taught | EntryKind::Typed))
        else {
            t.line("nothing to undo (the scene and a loaded script stay)");
            return;
        };
        let removed = last.text.clone();
        let entries = self.entries[..self.entries.len() - 1].to_vec();
        let source = SourceFile::new(source_name(&self.scene, &entries), script_text(&entries));
        let (plan, diags) = self.compile(&source);
        let Some(plan) = plan else {
            t.diagnostics(&diags, &source);
            return;
        };
        let target = self.executed.min(plan.steps.len());
        let moved = !self.unchanged_prefix(&plan) || target < self.executed;
        if !moved {
            self.history.forget(entries.len());
        } else {
            match self.restore_before(entries.len(), target, t) {
                Restored::Done => {
                    let time = self.time();
                    self.entries = entries;
                    self.plan = plan;
                    t.line(format!(
                        "undone: {}; the arm is back where it was before it ({time:.3} s simulated)",
                        first_line(&removed)
                    ));
                    return;
                }
                Restored::NotKept => t.line(format!(
                    "(undo keeps the state before each of the last {UNDO_SNAPSHOTS} commands; this one is older)"
                )),
                Restored::Unsuited => {}
            }
            if !self.replay(&plan, target, &View::plain(source), t) {
                return;
            }
        }
        self.entries = entries;
        self.plan = plan;
        self.executed = target;
        t.line(format!("undone: {}", first_line(&removed)));
    }

    /// [`Self::restore`], ending the log first: the simulated time goes back.
    fn restore_before(&mut self, entry: usize, executed: usize, t: &mut Transcript) -> Restored {
        if let Some((path, log)) = self.log.take() {
            finish_log(&path, log, t);
        }
        self.restore(entry, executed)
    }

    /// The scene and the executed steps of `plan` are those that have run.
    fn unchanged_prefix(&self, plan: &Plan) -> bool {
        let old = &self.plan;
        old.robot == plan.robot
            && old.tool == plan.tool
            && old.workpieces == plan.workpieces
            && old.start == plan.start
            && plan.steps.len() >= self.executed
            && old.steps[..self.executed] == plan.steps[..self.executed]
    }

    /// Rebuild the arm and run the first `count` steps of `plan` quietly.
    fn replay(&mut self, plan: &Plan, count: usize, view: &View, t: &mut Transcript) -> bool {
        let arm = match fresh_arm(plan, self.options.run) {
            Ok(a) => a,
            Err(e) => {
                t.line(format!("error: the simulated arm cannot be built: {e}"));
                return false;
            }
        };
        if let Some((path, log)) = self.log.take() {
            // Simulated time starts again at zero: the log ends here.
            finish_log(&path, log, t);
        }
        let old = self.arm.replace(arm);
        let ran = std::mem::take(&mut self.ran);
        let result = self.drive(plan, |s| s.steps(&plan.steps[..count]));
        match result {
            Some(Ok(())) => {
                self.retire(old, ran);
                self.ran = plan.steps[..count].to_vec();
                self.stopped = None;
                let time = self.inspect(|s| crate::plant::Plant::time(s.plant())).unwrap_or(0.0);
                t.line(format!(
                    "replayed the session from the start: {count} step{}, {time:.3} s simulated",
                    plural(count)
                ));
                true
            }
            Some(Err(stop)) => {
                view.show_stop(t, &stop_diagnostic(&stop));
                t.line("refused: replaying the session with this change ends in a protective stop; nothing changed");
                self.arm = old;
                self.ran = ran;
                self.clear_interrupt();
                false
            }
            None => {
                self.ran = ran;
                false
            }
        }
    }

    /// Execute `plan.steps[range]` one at a time on the arm, printing each step's line.
    pub fn run_steps(
        &mut self,
        plan: &Plan,
        range: std::ops::Range<usize>,
        view: &View,
        t: &mut Transcript,
    ) -> Result<(), Stop> {
        let flag = self.options.interrupt;
        self.log_ahead(plan, range.clone());
        for i in range {
            self.ran.push(plan.steps[i].clone());
            let outcome = self.drive(plan, |s| {
                let result = s.steps(&plan.steps[i..=i]);
                if result.is_err() {
                    // A stop with Ctrl-C still set would stop the rest at once.
                    if let Some(flag) = flag {
                        flag.store(false, Ordering::SeqCst);
                    }
                    let _ = s.come_to_rest();
                }
                let stop = result.as_ref().err().cloned();
                let summary = RunSummary::new(plan, s.reports().to_vec(), stop, 0.0, 0);
                // The command's own E121, as `tactus run` reports it (tester round 6: the
                // REPL showed the "held back" lines but no error).
                let last = s.reports().last().cloned().into_iter().collect();
                let held = RunSummary::new(plan, last, None, 0.0, 0).held_back_steps().next();
                (result, summary.step_text(s.reports().len().saturating_sub(1)), held)
            });
            let Some((result, text, held)) = outcome else {
                t.line("error: the arm is not available");
                return Ok(());
            };
            t.line(text.trim_end());
            if let Some(d) = held {
                view.show_stop(t, &d);
            }
            if let Err(stop) = result {
                // The steps logged ahead of this one will not run next.
                self.logged_steps = self.ran.len();
                view.show_stop(t, &stop_diagnostic(&stop));
                if stop.reason == StopReason::Interrupted {
                    if self.options.terminate.is_some_and(|f| f.load(Ordering::SeqCst)) {
                        t.line("terminated (SIGTERM): the arm is at rest");
                    } else {
                        t.line("interrupted: the arm is at rest; the session goes on");
                    }
                }
                return Err(stop);
            }
        }
        Ok(())
    }

    /// Hold the arm where the last command left it, simulated at the wall clock's pace,
    /// until `done` is set (by the prompt, when a line arrives). The live view and the log
    /// see every tick. A protective stop brings the arm to rest, as after a stopped
    /// command, and is returned for the next prompt to show; Ctrl-C ends the hold quietly.
    pub fn hold_idle(&mut self, done: &dyn Fn() -> bool) -> Option<Stop> {
        let plan = self.plan.clone();
        let after = self.held_after();
        let flag = self.options.interrupt;
        let outcome = self.drive_paced(&plan, false, |s| match s.hold_until(done, after, "hold") {
            Ok(()) => None,
            Err(stop) if stop.reason == StopReason::Interrupted => None,
            Err(stop) => {
                if let Some(flag) = flag {
                    flag.store(false, Ordering::SeqCst);
                }
                let _ = s.come_to_rest();
                Some(stop)
            }
        });
        let outcome = outcome.flatten();
        if outcome.is_some() {
            self.stopped
                .get_or_insert_with(|| "the hold between commands".to_string());
        }
        outcome
    }

    /// What the arm holds after: the last step run, else the script's last statement.
    fn held_after(&self) -> crate::plan::SourceRef {
        match self.executed.checked_sub(1) {
            Some(i) => self.plan.steps[i].span,
            None => self.last_entry_span(),
        }
    }

    /// SIGTERM: brake the arm where it is and record why in the log; the session ends.
    pub fn terminate(&mut self, t: &mut Transcript) {
        let plan = self.plan.clone();
        let after = self.held_after();
        self.clear_interrupt();
        self.drive_paced(&plan, false, |s| s.shut_down(after, "session end"));
        t.line("terminated (SIGTERM): the arm is braked; the session ends");
    }

    /// End the session: finish the log and the live view.
    pub fn finish(&mut self, t: &mut Transcript) {
        if let Some((path, log)) = self.log.take() {
            finish_log(&path, log, t);
        }
        if let Some(live) = self.live.take() {
            if let Err(e) = live.finish() {
                t.line(format!("error: {e}"));
            }
        }
    }

    /// The script's last statement line (not a comment or a blank line), for a stop while
    /// holding before any step ran: for the bundled scene, its `start home`.
    fn last_entry_span(&self) -> crate::plan::SourceRef {
        let text = self.text();
        let mut start = 0;
        let mut found = (0, text.len(), 1, 1);
        for (i, line) in text.split('\n').enumerate() {
            let body = line.trim();
            if !body.is_empty() && !body.starts_with("//") {
                let lead = line.len() - line.trim_start().len();
                found = (start + lead, start + line.trim_end().len(), i + 1, lead + 1);
            }
            start += line.len() + 1;
        }
        crate::plan::SourceRef {
            start: found.0,
            end: found.1,
            line: found.2,
            column: found.3,
        }
    }

    /// Run `f` on a session resumed on the arm, with the live view, the log and the
    /// interrupt flag attached; `None` when there is no arm.
    fn drive<R>(&mut self, plan: &Plan, f: impl FnOnce(&mut Session<'_, World>) -> R) -> Option<R> {
        self.drive_paced(plan, self.options.realtime, f)
    }

    /// [`Self::drive`], held to the wall clock by the live view's pacer when `realtime`.
    fn drive_paced<R>(
        &mut self,
        plan: &Plan,
        realtime: bool,
        f: impl FnOnce(&mut Session<'_, World>) -> R,
    ) -> Option<R> {
        let arm = self.arm.take()?;
        let mut pacer = Pacer::default();
        let mut fanout = Fanout::default();
        if let Some(live) = self.live.as_mut() {
            fanout.0.push(live);
        }
        if let Some((_, log)) = self.log.as_mut() {
            fanout.0.push(log);
        }
        if realtime {
            fanout.0.push(&mut pacer);
        }
        let started = crate::plant::Plant::time(&arm.world);
        let mut s = Session::resume(plan, arm.world, arm.held, self.options.run);
        if !fanout.0.is_empty() {
            s.record_to(&mut fanout as &mut dyn Recorder);
        }
        if let Some(flag) = self.options.interrupt {
            s.interrupt_on(flag);
        }
        let out = f(&mut s);
        let (world, held) = s.suspend();
        let ticks = (crate::plant::Plant::time(&world) - started) / self.options.run.sim.dt;
        self.work.ticks += ticks.round().max(0.0) as u64;
        self.arm = Some(Arm { world, held });
        Some(out)
    }

    fn clear_interrupt(&self) {
        if let Some(flag) = self.options.interrupt {
            flag.store(false, Ordering::SeqCst);
        }
    }

    /// Every step report so far, the simulated time and the ticks the effort limits clipped.
    pub fn reports(&mut self) -> (Vec<crate::runtime::StepReport>, f64, usize) {
        let held = self
            .arm
            .as_ref()
            .map(|a| (a.held.reports().to_vec(), a.held.saturated_ticks()));
        let time = self.inspect(|s| crate::plant::Plant::time(s.plant())).unwrap_or(0.0);
        held.map_or((Vec::new(), time, 0), |(r, n)| (r, time, n))
    }

    /// The plan a log of this arm carries: `plan` with the steps the arm ran, in the order
    /// it ran them (the numbering of the log's events and samples), then `plan.steps[ahead]`.
    fn log_plan(&self, plan: &Plan, ahead: std::ops::Range<usize>) -> Plan {
        let mut steps = self.ran.clone();
        steps.extend_from_slice(&plan.steps[ahead]);
        Plan {
            steps,
            // The script's name names the plots: `session`, not `<session>`.
            source: plan.source.trim_matches(['<', '>']).to_string(),
            ..plan.clone()
        }
    }

    /// Before `plan.steps[ahead]` run: the open log's `/plan` gets them (once for a
    /// `continue`, not once per step), so that `tactus plot` finds every step it names.
    pub fn log_ahead(&mut self, plan: &Plan, ahead: std::ops::Range<usize>) {
        let wanted = self.ran.len() + ahead.len();
        if self.log.is_none() || wanted <= self.logged_steps {
            return;
        }
        let logged = self.log_plan(plan, ahead);
        let time = self.time();
        if let Some((_, log)) = self.log.as_mut() {
            if log.set_plan(&logged, time).is_ok() {
                self.logged_steps = wanted;
            }
        }
    }

    /// Start recording the session to an MCAP file.
    pub fn log_start(&mut self, path: &Path, t: &mut Transcript) {
        if let Some((old, _)) = &self.log {
            t.line(format!(
                "refused: the session is being logged to `{}` (`log stop` first)",
                old.display()
            ));
            return;
        }
        let options = LogOptions {
            file: Some(path.to_path_buf()),
            ..Default::default()
        };
        match RunLog::start(&self.log_plan(&self.plan, 0..0), &options) {
            Ok(log) => {
                t.line(format!("logging to `{}` from the next command on", path.display()));
                self.log = Some((path.to_path_buf(), log));
                self.logged_steps = self.ran.len();
            }
            Err(e) => t.line(format!("error: {e}")),
        }
    }

    pub fn log_stop(&mut self, t: &mut Transcript) {
        match self.log.take() {
            Some((path, log)) => finish_log(&path, log, t),
            None => t.line("no log is being written (`log start FILE.mcap`)"),
        }
    }
}

/// A protective stop's E060 as the REPL shows it: its advice names what the REPL has.
pub fn stop_diagnostic(stop: &Stop) -> crate::diag::Diagnostic {
    let d = stop.diagnostic();
    match stop.reason {
        StopReason::RunTooLong { .. } => {
            d.help("each command runs under a time bound; raise it with `tactus repl --max-time SECONDS`")
        }
        StopReason::Interrupted => d.help("the command was interrupted (Ctrl-C; SIGTERM ends the session)"),
        _ => d,
    }
}

pub fn finish_log(path: &Path, log: RunLog, t: &mut Transcript) {
    match log.finish() {
        Ok(report) => t.line(format!(
            "log: `{}`, {} messages, {:.1} MB",
            path.display(),
            report.stats.messages(),
            report.bytes as f64 / 1e6
        )),
        Err(e) => t.line(format!("error: {e}")),
    }
}

fn fresh_arm(plan: &Plan, options: RunOptions) -> Result<Arm, crate::sim::SimError> {
    let (world, held) = Session::simulated(plan, options)?.suspend();
    Ok(Arm { world, held })
}

/// The loader for the scene's files.
pub fn loader(scene: &SceneSource) -> Box<dyn Loader> {
    match scene {
        SceneSource::Bundled => Box::new(crate::bundled::loader()),
        SceneSource::File { dir, .. } => Box::new(plan::FsLoader::new(dir.clone())),
    }
}

/// The name diagnostics give the session's script: the loaded file's while nothing was
/// typed after it, else `<session>` (`list` shows its lines).
fn source_name(scene: &SceneSource, entries: &[Entry]) -> String {
    match (scene, entries) {
        (SceneSource::File { script, .. }, [only]) if only.kind == EntryKind::Loaded => script.display().to_string(),
        _ => "<session>".to_string(),
    }
}

pub fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}

pub fn first_line(text: &str) -> &str {
    text.lines().next().unwrap_or("")
}

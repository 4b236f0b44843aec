//! Stage: the teaching REPL (`tactus repl`), a teach pendant in a terminal over the same
//! checker and runtime as `tactus run`: jog, teach poses, try statements live on the
//! simulated arm, step through a script, save what was taught. docs/repl.md describes it.

pub mod command;
mod files;
pub mod help;
mod inspect;
pub mod jog;
pub mod line;
pub mod session;
pub mod transcript;
pub mod view;

use command::ReplCommand;
use line::{Read, Reader, Vocabulary, CONTINUATION, PROMPT};
use session::{EntryKind, SessionOptions, TeachSession};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use transcript::Transcript;

/// How a session ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ended {
    /// `quit`, Ctrl-D, the end of the input, or a closed output.
    Quit,
    /// SIGTERM: the arm was braked and the log finished.
    Terminated,
}

/// SIGTERM arrived (the session ends).
fn terminated(options: &SessionOptions) -> bool {
    options.terminate.is_some_and(|f| f.load(Ordering::SeqCst))
}

/// Read lines from `input` until `quit`, the end or SIGTERM, each executed on `session`.
/// `before_end` runs when SIGTERM ends the session, before anything more is printed (a
/// terminal left in the line editor's raw mode is restored there).
pub fn run(
    mut session: TeachSession,
    input: &Reader,
    t: &mut Transcript,
    vocabulary: Option<&Arc<Mutex<Vocabulary>>>,
    before_end: &dyn Fn(),
) -> Ended {
    set_names(vocabulary, &session);
    let options = session.options;
    // After a hold that stopped, the arm rests until a command moves it (holding again
    // where it stopped would stop again at once).
    let mut rests = false;
    let ended = loop {
        if t.broken {
            break Ended::Quit;
        }
        let text = match read_statement(&mut session, input, t, &mut rests) {
            Statement::Text(text) => text,
            Statement::End => break Ended::Quit,
            Statement::Terminated => break Ended::Terminated,
        };
        if text.trim().is_empty() {
            continue;
        }
        // A Ctrl-C that came while no command ran is not meant for the next one.
        if let Some(flag) = options.interrupt {
            flag.store(false, Ordering::SeqCst);
        }
        let before = session.time();
        let go_on = execute(&mut session, &text, t);
        if terminated(&options) {
            break Ended::Terminated;
        }
        if !go_on {
            break Ended::Quit;
        }
        rests = rests && session.time() == before;
        set_names(vocabulary, &session);
    };
    if ended == Ended::Terminated {
        before_end();
        session.terminate(t);
    }
    session.finish(t);
    ended
}

/// The names Tab completes (`None`: no line editor, nothing to complete).
fn set_names(vocabulary: Option<&Arc<Mutex<Vocabulary>>>, session: &TeachSession) {
    let Some(vocabulary) = vocabulary else { return };
    let names = names(session);
    *vocabulary.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = names;
}

/// What reading a statement gave.
enum Statement {
    Text(String),
    End,
    Terminated,
}

/// One line from `input`. While it is awaited the arm holds (on a terminal, or with
/// `--hold-between-commands`) at the wall clock's pace, except between the steps of a
/// loaded script; a protective stop of the hold is shown when the line arrives, and the
/// arm then rests. `None`: SIGTERM came first.
fn read_line(
    session: &mut TeachSession,
    input: &Reader,
    t: &mut Transcript,
    rests: &mut bool,
    prompt: &'static str,
) -> Option<Read> {
    let options = session.options;
    input.request(prompt);
    // Between two steps of a loaded script the simulation pauses, as a debugger does at a
    // breakpoint: any hold there, even one that keeps the force, is another start for the
    // next step than the run has (on the whiteboard the wipe measures 0.807 N RMS after a
    // 0.7 s pressing hold, 0.854 N in `tactus run`), and stepping must give the run's numbers.
    let holding = options.hold_between && !*rests && session.pending() == 0;
    let stop = if holding {
        session.hold_idle(&|| input.ready() || terminated(&options))
    } else {
        None
    };
    let read = input.wait(&|| terminated(&options))?;
    if let Some(stop) = stop {
        report_idle_stop(session, &stop, t);
        *rests = true;
    }
    Some(read)
}

/// The E060 of a hold between commands, shown when the next line arrives.
fn report_idle_stop(session: &TeachSession, stop: &crate::runtime::Stop, t: &mut Transcript) {
    let mut diagnostic =
        session::stop_diagnostic(stop).label("protective stop while the arm held here, between commands");
    if matches!(
        stop.reason,
        crate::runtime::StopReason::ForceLimit { .. } | crate::runtime::StopReason::MomentLimit { .. }
    ) {
        diagnostic = diagnostic
            .help("the arm pressed past the always-on contact limit while holding; `retreat` or move it clear");
    }
    t.stop(&diagnostic, &session.source());
    t.line("the arm is at rest where the hold stopped, paused until a command moves it; the session goes on");
}

/// One statement: a line, and more lines while a block's braces are open.
fn read_statement(session: &mut TeachSession, input: &Reader, t: &mut Transcript, rests: &mut bool) -> Statement {
    let mut text = match read_line(session, input, t, rests, PROMPT) {
        None => return Statement::Terminated,
        Some(Read::Line(l)) => l,
        Some(Read::Interrupted) => return Statement::Text(String::new()),
        Some(Read::Refused(e)) => {
            t.line(e);
            return Statement::Text(String::new());
        }
        Some(Read::End) => return Statement::End,
    };
    while line::open_braces(&text) > 0 {
        match read_line(session, input, t, rests, CONTINUATION) {
            None => return Statement::Terminated,
            Some(Read::Line(l)) => {
                text.push('\n');
                text.push_str(&l);
            }
            Some(Read::Interrupted) => {
                t.line("(block dropped)");
                return Statement::Text(String::new());
            }
            Some(Read::Refused(e)) => {
                t.line(e);
                t.line("(block dropped)");
                return Statement::Text(String::new());
            }
            Some(Read::End) => break,
        }
    }
    Statement::Text(text)
}

/// Execute one statement or REPL command; `false` ends the session.
pub fn execute(session: &mut TeachSession, text: &str, t: &mut Transcript) -> bool {
    let command = match command::parse(text) {
        None => {
            session.statement(text, EntryKind::Typed, t);
            return true;
        }
        Some(Err(e)) => {
            t.line(format!("error: {e}"));
            return true;
        }
        Some(Ok(c)) => c,
    };
    match command {
        ReplCommand::Quit => return false,
        ReplCommand::Jog(jog) => {
            if session.pending() > 0 {
                t.line("refused: the loaded script has steps to go; `next` or `continue` first");
                return true;
            }
            let q = session.q();
            match jog::statement(&session.plan, &q, &jog) {
                Ok(statement) => {
                    t.line(format!("  = {statement}"));
                    let synthesis = view::Synthesis {
                        typed: text,
                        pieces: Vec::new(),
                    };
                    session.synthesized(&statement, EntryKind::Typed, &synthesis, t);
                }
                Err(e) => t.line(e),
            }
        }
        ReplCommand::Where { frame } => match inspect::where_text(session, frame.as_deref()) {
            Ok(text) | Err(text) => t.line(text),
        },
        ReplCommand::Teach { name, frame } => match inspect::taught_pose(session, &name, frame.as_deref()) {
            Ok(statement) => {
                let synthesis = view::Synthesis::copying(text, &statement, &name);
                if session.synthesized(&statement, EntryKind::Taught, &synthesis, t) {
                    t.line(format!("taught: {statement}"));
                }
            }
            Err(e) => t.line(format!("error: {e}")),
        },
        ReplCommand::List => t.line(inspect::list_text(session)),
        ReplCommand::Undo => session.undo(t),
        ReplCommand::Policy(p) => {
            let statement = format!("set policy {p}");
            let synthesis = view::Synthesis::copying(text, &statement, &p);
            session.synthesized(&statement, EntryKind::Typed, &synthesis, t);
        }
        ReplCommand::Save(path, replace) => files::save(session, &path, replace, t),
        ReplCommand::Load(path) => {
            if let Some(mut loaded) = files::load(&path, session.options, t) {
                let typed = session
                    .entries
                    .iter()
                    .filter(|e| matches!(e.kind, EntryKind::Taught | EntryKind::Typed))
                    .count();
                if typed > 0 {
                    t.line(format!(
                        "note: what was taught and typed before ({typed} entr{}) is gone; `save` first keeps it",
                        if typed == 1 { "y" } else { "ies" }
                    ));
                }
                loaded.live = session.live.take();
                // The loaded script starts on a new arm, its clock at zero: the log ends here.
                if let Some((path, log)) = session.log.take() {
                    session::finish_log(&path, log, t);
                }
                *session = loaded;
            }
        }
        ReplCommand::Next => step(session, false, t),
        ReplCommand::Continue => step(session, true, t),
        ReplCommand::Break(line) => breakpoint(session, line, t),
        ReplCommand::BreakClear => {
            session.breakpoints.clear();
            t.line("no breakpoints");
        }
        ReplCommand::ShowPlan => t.line(inspect::plan_text(session)),
        ReplCommand::LogStart(path) => session.log_start(&path, t),
        ReplCommand::LogStop => session.log_stop(t),
        ReplCommand::Help(topic) => t.line(help::text(topic.as_deref())),
    }
    true
}

/// `next` (one step) or `continue` (to the end or the next breakpoint line).
fn step(session: &mut TeachSession, to_break: bool, t: &mut Transcript) {
    if session.pending() == 0 {
        t.line("nothing to run: every step of the plan has run (`load FILE` to step through a script)");
        return;
    }
    let plan = session.plan.clone();
    let view = view::View::plain(session.source());
    let from = session.executed;
    let end = if to_break {
        (from + 1..plan.steps.len())
            .find(|i| session.breakpoints.contains(&plan.steps[*i].span.line))
            .unwrap_or(plan.steps.len())
    } else {
        from + 1
    };
    session.log_ahead(&plan, from..end);
    for i in from..end {
        let stopped = session.run_steps(&plan, i..i + 1, &view, t).is_err();
        session.executed = i + 1;
        if stopped {
            t.line(format!(
                "the arm is at rest; {} step{} left (`next` goes on from here)",
                session.pending(),
                session::plural(session.pending())
            ));
            return;
        }
    }
    if session.pending() == 0 {
        let (reports, time, saturated) = session.reports();
        let summary = crate::runtime::RunSummary::new(&plan, reports, None, time, saturated);
        t.line(summary);
    } else if to_break {
        let next = &plan.steps[session.executed];
        t.line(format!(
            "breakpoint: step {} at line {} is next",
            session.executed + 1,
            next.span.line
        ));
    }
}

fn breakpoint(session: &mut TeachSession, line: Option<usize>, t: &mut Transcript) {
    let lines: Vec<usize> = session.plan.steps.iter().map(|s| s.span.line).collect();
    match line {
        None if session.breakpoints.is_empty() => t.line("no breakpoints (`break LINE`)"),
        None => {
            let list: Vec<String> = session.breakpoints.iter().map(usize::to_string).collect();
            t.line(format!("breakpoints at lines {}", list.join(", ")));
        }
        Some(n) if lines.contains(&n) => {
            session.breakpoints.insert(n);
            t.line(format!("breakpoint at line {n}"));
        }
        Some(n) => {
            let mut starts = lines.clone();
            starts.dedup();
            let starts: Vec<String> = starts.iter().map(usize::to_string).collect();
            t.line(format!(
                "error: no step starts on line {n}; steps start on lines {}",
                starts.join(", ")
            ));
        }
    }
}

/// Pose, frame and joint names of the session, for completion.
fn names(session: &TeachSession) -> Vocabulary {
    let source = session.source();
    let (program, _) = crate::syntax::parse(&source);
    let mut names: Vec<String> = program
        .items
        .iter()
        .filter_map(|i| match &i.kind {
            crate::syntax::ast::ItemKind::Pose(p) => Some(p.name.node.clone()),
            _ => None,
        })
        .collect();
    names.extend(session.plan.frames.iter().map(|f| f.name.clone()));
    names.push("world".into());
    let model = &session.plan.robot.model;
    names.extend((1..=model.dof()).map(|i| format!("J{i}")));
    names.extend(model.joints.iter().map(|j| j.name.clone()));
    Vocabulary { names }
}

/// Open the session `tactus repl [SCRIPT]` starts with: the script loaded (not run), or
/// the bundled whiteboard scene.
pub fn open(script: Option<&std::path::Path>, options: SessionOptions, t: &mut Transcript) -> Option<TeachSession> {
    t.line("Tactus teaching REPL: `help` lists the commands, `quit` or Ctrl-D ends.");
    match script {
        Some(path) => files::load(path, options, t),
        None => {
            let session = TeachSession::open(
                session::bundled_scene(),
                EntryKind::Scene,
                session::SceneSource::Bundled,
                options,
                t,
            )?;
            t.line("scene: the bundled whiteboard (robot rpy6, tool eraser, frame board, poses home and start); the arm is at home");
            Some(session)
        }
    }
}

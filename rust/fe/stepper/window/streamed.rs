//! One run with its records streamed (recorder.rs, `Stream`): the same plan as
//! `run_with_window` (window::plan, the one rule), the window or the full model stepped the
//! same way, only the records handed to a sink a chunk at a time instead of held, so that the
//! run's memory does not grow with the records it makes.
use super::{plan, Plan, WindowInfo, WindowMode, WindowRun, WindowSolve};
use crate::error::Result;
use crate::fe::model::Model;
use crate::fe::recorder::Sink;
use crate::fe::stepper::{run_streamed, Progress, RunOutput};

/// Run one model as `run_with_window(model, full_field, mode, progress)` does, its records
/// streamed to `sink`: the output holds the records after the last chunk, and what the window
/// did (or why the full model ran). An error of the sink stops the run with it.
pub fn run_with_window_streamed<'a>(
    model: &'a Model,
    full_field: bool,
    mode: WindowMode,
    sink: Sink<'a>,
    progress: Progress,
) -> Result<RunOutput> {
    match plan(model, full_field, mode)? {
        Plan::Window(b, ahead_m, behind_m) => {
            let mut run = WindowRun::new(model, b, ahead_m, behind_m, WindowSolve::default())?;
            run.member.stream_to(sink)?;
            run.run(progress)
        }
        Plan::Full(note) => {
            let mut out = run_streamed(model, full_field, sink, progress)?;
            out.window = Some(WindowInfo { note, ..WindowInfo::default() });
            Ok(out)
        }
    }
}

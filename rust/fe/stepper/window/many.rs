//! Several runs asked for a window (an ensemble, a study's chunk): each member whose own run
//! would step the window steps it alone (the window's schedule follows its train and its
//! blocks' factors are cached by value per run); the others step the full model together in
//! lockstep groups (`run_many`), each saying why it ran the full model. Every member's output
//! is the one `run_with_window` gives it alone: the window's runs are the same code, and a
//! lockstep member is bit for bit the run alone (tests/test_ensemble.py).
use super::{plan, run_with_window, Plan, WindowInfo, WindowMode};
use crate::fe::model::Model;
use crate::fe::stepper::{run_many, MemberError, Progress, RunOutput};

/// Run `models` in `mode`; outputs in order, progress over the steps of all of them.
pub fn run_many_with_window(
    models: &[&Model],
    full_field: bool,
    mode: WindowMode,
    progress: Progress,
) -> std::result::Result<Vec<RunOutput>, MemberError> {
    let mut windowed = Vec::new();
    let mut full: Vec<(usize, String)> = Vec::new();
    for (i, m) in models.iter().enumerate() {
        match plan(m, full_field, mode).map_err(|e| (i, e))? {
            Plan::Window(..) => windowed.push(i),
            Plan::Full(note) => full.push((i, note)),
        }
    }
    let total: usize = models.iter().map(|m| m.n_steps).sum();
    let mut outputs: Vec<Option<RunOutput>> = (0..models.len()).map(|_| None).collect();
    let mut offset = 0;
    if !full.is_empty() {
        let members: Vec<&Model> = full.iter().map(|(i, _)| models[*i]).collect();
        let outs = run_many(&members, full_field, &mut |done, _| progress(offset + done, total))
            .map_err(|(m, e)| (full[m].0, e))?;
        for ((i, note), mut o) in full.into_iter().zip(outs) {
            o.window = Some(WindowInfo { note, ..WindowInfo::default() });
            offset += models[i].n_steps;
            outputs[i] = Some(o);
        }
    }
    for i in windowed {
        let o = run_with_window(models[i], full_field, mode, &mut |done, _| progress(offset + done, total))
            .map_err(|e| (i, e))?;
        offset += models[i].n_steps;
        outputs[i] = Some(o);
    }
    Ok(outputs.into_iter().map(|o| o.expect("every run was planned")).collect())
}

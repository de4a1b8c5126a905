//! The sections and deck ends whose DOFs stay exactly zero, for the every-step peaks (peaks.rs,
//! `Peaks::set_still`): those reading only blocks ahead of the window (never written before they
//! enter it) or behind the tail's far end (zeroed when they left the window and when dropped
//! from the tail, or at t = 0 behind the first window). Their trackers take zeros until at rest
//! and then no step: a step would change nothing (the same extremes bit for bit). On a long
//! line most decks are ahead or dropped: their peaks were most of the step's cost that grew with
//! the line (issue 33).
use super::blocks::Blocks;
use super::{block_of_dof, WindowRun};
use crate::fe::recorder::Probes;

/// The blocks (first, last) whose DOFs each section's and each deck end's peaks read (None:
/// no DOF, a constant zero).
pub(super) struct Reach {
    sections: Vec<Option<(usize, usize)>>,
    ends: Vec<Option<(usize, usize)>>,
}

impl Reach {
    /// Of the sections (deflection, slope, moment) and deck ends (deflection, slope) of `probes`.
    pub(super) fn of(blocks: &Blocks, probes: &Probes) -> Reach {
        let reach = |fs: &[&[(usize, f64)]]| -> Option<(usize, usize)> {
            let mut dofs = fs.iter().flat_map(|f| f.iter().map(|&(d, _)| d));
            let first = dofs.next()?;
            let (lo, hi) = dofs.fold((first, first), |(l, h), d| (l.min(d), h.max(d)));
            // A DOF in no block: never still (blocks 0 to past the last).
            Some(match (block_of_dof(blocks, lo), block_of_dof(blocks, hi)) {
                (Some(l), Some(h)) => (l, h),
                _ => (0, usize::MAX),
            })
        };
        Reach {
            sections: probes.sections.iter().map(|s| reach(&[&s.disp, &s.rotation, &s.moment])).collect(),
            ends: probes.ends.iter().map(|s| reach(&[&s.disp, &s.rotation])).collect(),
        }
    }
}

impl WindowRun<'_> {
    /// The sections and deck ends still until the next jump: every block they read is before
    /// the first block in the tail or the window, or at or after the window's end.
    pub(super) fn set_still(&mut self) {
        let live = self.tail.blocks.first().map_or(self.b_lo, |j| j.block).min(self.b_lo);
        let b_hi = self.b_hi;
        let still = |r: &Option<(usize, usize)>| r.is_none_or(|(lo, hi)| hi < live || lo >= b_hi);
        let Reach { sections, ends } = &self.still;
        self.member.set_still(|i| still(&sections[i]), |i| still(&ends[i]));
    }
}

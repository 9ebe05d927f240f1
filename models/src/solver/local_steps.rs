//! Local time stepping: a vessel with more cells than the global time step resolves (a steep
//! taper, [`super::SolverConfig::max_taper_per_cell`]) takes as many local steps per global
//! step as its shorter cells need at that step ([`super::time_step`]), so that they do not cut
//! the global time step.
//!
//! At each local step the nodes at its ends are solved again at that step's half time: the
//! vessel's own characteristic is traced over its local step, a neighbour's (which takes one
//! global step) from its state at t^n over twice the time to that half time. Pressure is
//! continuous at every local step, as at any node. A neighbour's face for its one step is the
//! mean of its local faces: it receives exactly the volume the node sent, so mass is conserved
//! as everywhere else, and the mean of faces at times symmetric about t^{n+1/2} is its face
//! there to second order. (Solving the node once per global step and handing the vessel the
//! node's flow leaves a pressure jump between node and vessel: the relation traced over the
//! global step does not match the steady state of the vessel's shorter steps, 0.14-0.22 mmHg
//! at the ends of the 5 mm basilar artery, which moved 1.5% of its mean flow; BENCHMARKS.md.)

use super::Solver;
use super::solution::{Trace, VolumeBudget};
use crate::SolverError;
use crate::tree::Tree;

/// The vessels that take the same number of local steps, and the nodes they meet.
#[derive(Debug, Clone, Default)]
pub(super) struct LocalGroup {
    /// Local steps per global step.
    pub substeps: usize,
    /// The vessels (indices).
    pub vessels: Vec<usize>,
    /// The nodes at their ends (indices).
    pub nodes: Vec<usize>,
}

/// Each node's local steps per global step (the most of its vessels'), and the groups. Vessels
/// in local steps that meet at a node take the same number (the largest of theirs), so that a
/// node is solved at one set of times; `substeps` (per vessel) is raised to match.
pub(super) fn local_groups(tree: &Tree, substeps: &mut [usize]) -> (Vec<usize>, Vec<LocalGroup>) {
    let ends = |v: usize| [tree.proximal_node(v), tree.distal_node(v)];
    let node_substeps = loop {
        let node_substeps: Vec<usize> = tree
            .nodes()
            .iter()
            .map(|n| {
                n.incoming
                    .iter()
                    .chain(&n.outgoing)
                    .map(|&v| substeps[v])
                    .max()
                    .unwrap_or(1)
            })
            .collect();
        let mut changed = false;
        for (v, s) in substeps.iter_mut().enumerate() {
            let k = ends(v).map(|n| node_substeps[n]).into_iter().max().unwrap_or(1);
            if *s > 1 && k > *s {
                *s = k;
                changed = true;
            }
        }
        if !changed {
            break node_substeps;
        }
    };
    let mut counts: Vec<usize> = substeps.iter().copied().filter(|&k| k > 1).collect();
    counts.sort_unstable();
    counts.dedup();
    let groups = counts
        .into_iter()
        .map(|k| LocalGroup {
            substeps: k,
            vessels: (0..substeps.len()).filter(|&v| substeps[v] == k).collect(),
            nodes: (0..node_substeps.len()).filter(|&n| node_substeps[n] == k).collect(),
        })
        .collect();
    (node_substeps, groups)
}

impl Solver<'_> {
    /// Advances group `group`'s vessels from t^n = `t` to t + `dt` in their local steps, solving
    /// their nodes at every local step, and sets their neighbours' faces at those nodes to the
    /// mean of the local ones. Records output sample `sample` at the group's probes.
    pub(super) fn local_steps(
        &mut self,
        group: usize,
        t: f64,
        dt: f64,
        sample: Option<usize>,
        traces: &mut [Trace],
        budget: &mut VolumeBudget,
    ) -> Result<(), SolverError> {
        // Taken out for the steps (the node solves borrow the solver), then put back.
        let g = std::mem::take(&mut self.clock.groups[group]);
        let result = self.advance_group(&g, t, dt, sample, traces, budget);
        self.clock.groups[group] = g;
        result
    }

    /// [`Solver::local_steps`] of group `g`.
    fn advance_group(
        &mut self,
        g: &LocalGroup,
        t: f64,
        dt: f64,
        sample: Option<usize>,
        traces: &mut [Trace],
        budget: &mut VolumeBudget,
    ) -> Result<(), SolverError> {
        let k = g.substeps;
        let h = dt / k as f64;
        let nodes = self.tree.nodes();
        for &node in &g.nodes {
            for (v, _) in nodes[node].ends() {
                self.scratch.summed_faces[v] = [[0.0; 3]; 2];
            }
        }
        for m in 0..k {
            if m > 0 {
                for &v in &g.vessels {
                    self.predict(v, h);
                }
            }
            for &node in &g.nodes {
                self.solve_node(node, t, (m as f64 + 0.5) * h, h, budget)?;
            }
            if m == 0
                && let Some(i) = sample
            {
                self.sample(i, traces, k);
            }
            for &v in &g.vessels {
                self.correct(v, h);
            }
        }
        // The neighbours' faces: the mean over the local steps.
        for &node in &g.nodes {
            for (v, distal) in nodes[node].ends() {
                if self.clock.substeps[v] == 1 {
                    let mean = self.scratch.summed_faces[v][distal as usize].map(|s| s / k as f64);
                    self.state.vessels[v].set_end(distal, mean);
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Refined vessels meeting at nodes take the largest count among them, through a chain;
    /// their other neighbours keep one step, and every node they touch is solved at that count.
    #[test]
    fn vessels_in_local_steps_that_meet_take_one_count() {
        let tree = Tree::named_or_file("reymond96").unwrap();
        let root = 0;
        let child = tree.nodes()[tree.distal_node(root)].outgoing[0];
        let grandchild = tree.nodes()[tree.distal_node(child)].outgoing[0];
        let mut substeps = vec![1; tree.vessels.len()];
        (substeps[root], substeps[child], substeps[grandchild]) = (2, 3, 4);
        let (node_substeps, groups) = local_groups(&tree, &mut substeps);
        let chain = [root, child, grandchild];
        for (v, &k) in substeps.iter().enumerate() {
            assert_eq!(k, if chain.contains(&v) { 4 } else { 1 }, "vessel {v}");
        }
        assert_eq!(groups.len(), 1);
        assert_eq!((groups[0].substeps, &groups[0].vessels[..]), (4, &chain[..]));
        let mut touched: Vec<usize> = chain
            .iter()
            .flat_map(|&v| [tree.proximal_node(v), tree.distal_node(v)])
            .collect();
        touched.sort_unstable();
        touched.dedup();
        assert_eq!(groups[0].nodes, touched);
        for (n, &k) in node_substeps.iter().enumerate() {
            assert_eq!(k, if touched.contains(&n) { 4 } else { 1 }, "node {n}");
        }
    }
}

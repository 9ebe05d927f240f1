//! Junction topology: vessel ends grouped into nodes ([`Node`]) and the vessels' topological
//! order, built once when a tree is validated.

use super::Tree;
use crate::TreeError;

/// A junction or end point: where vessel ends, Windkessels and the inflow meet at one pressure.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Node {
    /// Vessels whose distal end is here.
    pub incoming: Vec<usize>,
    /// Vessels whose proximal end is here.
    pub outgoing: Vec<usize>,
    /// Windkessel outlets here.
    pub windkessels: Vec<usize>,
    /// Whether the prescribed inflow enters here.
    pub inlet: bool,
}

impl Node {
    /// The vessel ends here, incoming first: (vessel, whether it is the vessel's distal end).
    pub fn ends(&self) -> impl Iterator<Item = (usize, bool)> + '_ {
        self.incoming
            .iter()
            .map(|&v| (v, true))
            .chain(self.outgoing.iter().map(|&v| (v, false)))
    }
}

impl Tree {
    /// Checks the graph (one inlet without parents, no orphans, no cycles, no open ends) and
    /// groups vessel ends into nodes.
    pub(super) fn build_topology(&mut self) -> Result<(), TreeError> {
        let n = self.vessels.len();
        // Parents and topological order (Kahn from the inlet).
        let mut parents = vec![Vec::new(); n];
        for (i, v) in self.vessels.iter().enumerate() {
            for &d in &v.daughters {
                parents[d].push(i);
            }
        }
        if let Some(&p) = parents[self.inlet_vessel].first() {
            return Err(TreeError::InletHasParent {
                vessel: self.vessels[self.inlet_vessel].id,
                parent: self.vessels[p].id,
            });
        }
        for (i, p) in parents.iter().enumerate() {
            if p.is_empty() && i != self.inlet_vessel {
                return Err(TreeError::Orphan {
                    vessel: self.vessels[i].id,
                    inlet: self.vessels[self.inlet_vessel].id,
                });
            }
        }
        let mut indegree: Vec<usize> = parents.iter().map(Vec::len).collect();
        let mut order = vec![self.inlet_vessel];
        let mut head = 0;
        while head < order.len() {
            let v = order[head];
            head += 1;
            for &d in &self.vessels[v].daughters {
                indegree[d] -= 1;
                if indegree[d] == 0 {
                    order.push(d);
                }
            }
        }
        if order.len() < n {
            // Walk daughters among the unplaced vessels until one repeats: it lies on a cycle.
            let placed: std::collections::HashSet<usize> = order.iter().copied().collect();
            let mut v = (0..n).find(|i| !placed.contains(i)).expect("some vessel unplaced");
            let mut seen = vec![false; n];
            while !seen[v] {
                seen[v] = true;
                v = *self.vessels[v]
                    .daughters
                    .iter()
                    .find(|d| !placed.contains(d))
                    .unwrap_or(&v);
            }
            return Err(TreeError::Cycle {
                vessel: self.vessels[v].id,
            });
        }
        // Vessel ends -> nodes by union-find: end 2i = proximal of i, 2i+1 = distal of i.
        let mut uf: Vec<usize> = (0..2 * n).collect();
        fn find(uf: &mut [usize], mut a: usize) -> usize {
            while uf[a] != a {
                uf[a] = uf[uf[a]];
                a = uf[a];
            }
            a
        }
        for (i, v) in self.vessels.iter().enumerate() {
            for &d in &v.daughters {
                let (a, b) = (find(&mut uf, 2 * i + 1), find(&mut uf, 2 * d));
                uf[a] = b;
            }
        }
        let mut node_of_root = std::collections::HashMap::new();
        let mut nodes: Vec<Node> = Vec::new();
        let mut node_id = |uf: &mut Vec<usize>, end: usize, nodes: &mut Vec<Node>| {
            let r = find(uf, end);
            *node_of_root.entry(r).or_insert_with(|| {
                nodes.push(Node::default());
                nodes.len() - 1
            })
        };
        let mut proximal_node = vec![0; n];
        let mut distal_node = vec![0; n];
        for &i in &order {
            proximal_node[i] = node_id(&mut uf, 2 * i, &mut nodes);
            distal_node[i] = node_id(&mut uf, 2 * i + 1, &mut nodes);
        }
        for &i in &order {
            nodes[proximal_node[i]].outgoing.push(i);
            nodes[distal_node[i]].incoming.push(i);
        }
        nodes[proximal_node[self.inlet_vessel]].inlet = true;
        for (k, w) in self.windkessels.iter().enumerate() {
            nodes[distal_node[w.vessel]].windkessels.push(k);
        }
        for &i in &order {
            let node = &nodes[distal_node[i]];
            if node.outgoing.is_empty() && node.windkessels.is_empty() {
                return Err(TreeError::OpenEnd {
                    vessel: self.vessels[i].id,
                });
            }
        }
        self.nodes = nodes;
        self.proximal_node = proximal_node;
        self.distal_node = distal_node;
        self.order = order;
        Ok(())
    }
}

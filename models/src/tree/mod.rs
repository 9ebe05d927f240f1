//! Arterial networks as data: the file format ([`spec`]), the validated in-memory model
//! ([`Tree`]) and its junction topology ([`Node`]).
//!
//! A network is a directed acyclic graph of vessels: each vessel's distal end feeds the
//! proximal ends of its daughters. A vessel listed by two parents (an anastomosis, e.g. the
//! basilar artery fed by both vertebrals) joins those parents at one junction, so a junction
//! may have several incoming vessels. Windkessel outlets hang at vessels' distal ends.

pub mod builtin;
pub mod spec;

use std::path::Path;

use crate::TreeError;
use crate::inflow::Inflow;
pub use spec::{SCHEMA_VERSION, SiteSpec, TreeSpec, TubeLawSpec, VesselSpec, WindkesselSpec};

/// Blood density and viscosity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blood {
    /// Density rho, kg/m^3.
    pub density_kg_m3: f64,
    /// Dynamic viscosity mu, Pa s.
    pub viscosity_pa_s: f64,
}

/// Velocity profile constants of the 1-D model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    /// Momentum-flux coefficient alpha.
    pub alpha: f64,
    /// Profile exponent gamma.
    pub gamma: f64,
}

impl Profile {
    /// Friction coefficient K_R = 2 (gamma + 2) pi mu / rho, m^2/s: the momentum source is
    /// -K_R Q / A (gamma = 2: Poiseuille, 8 mu u / (rho R^2)).
    pub fn friction_m2_s(&self, blood: &Blood) -> f64 {
        2.0 * (self.gamma + 2.0) * std::f64::consts::PI * blood.viscosity_pa_s / blood.density_kg_m3
    }
}

/// Wall properties of one vessel, matching the tree's tube law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Wall {
    /// Reymond law: pulse wave velocity at the reference pressure, m/s.
    Reymond {
        /// PWV at p_ref, m/s.
        pwv_m_s: f64,
    },
    /// Linear elastic law: Young's modulus (Pa) and wall thickness (m).
    Elastic {
        /// Young's modulus E, Pa.
        youngs_modulus_pa: f64,
        /// Wall thickness h0, m.
        wall_thickness_m: f64,
    },
}

/// One validated vessel.
#[derive(Debug, Clone, PartialEq)]
pub struct Vessel {
    /// Id from the file.
    pub id: u32,
    /// Anatomical name.
    pub name: String,
    /// Length L, m.
    pub length_m: f64,
    /// Reference radius at x = 0, m.
    pub radius_proximal_m: f64,
    /// Reference radius at x = L, m.
    pub radius_distal_m: f64,
    /// Wall parameters.
    pub wall: Wall,
    /// Indices (into [`Tree::vessels`]) of the daughters.
    pub daughters: Vec<usize>,
}

impl Vessel {
    /// Reference radius at position x (linear taper), m.
    pub fn radius_at(&self, x_m: f64) -> f64 {
        let w = (x_m / self.length_m).clamp(0.0, 1.0);
        self.radius_proximal_m + w * (self.radius_distal_m - self.radius_proximal_m)
    }

    /// Reference area at position x, m^2.
    pub fn area_at(&self, x_m: f64) -> f64 {
        let r = self.radius_at(x_m);
        std::f64::consts::PI * r * r
    }
}

/// A three-element Windkessel outlet.
#[derive(Debug, Clone, PartialEq)]
pub struct Windkessel {
    /// Index of the vessel at whose distal end it sits.
    pub vessel: usize,
    /// Label.
    pub name: String,
    /// R1, Pa s/m^3.
    pub r1_pa_s_m3: f64,
    /// R2, Pa s/m^3.
    pub r2_pa_s_m3: f64,
    /// C, m^3/Pa.
    pub c_m3_pa: f64,
    /// Id (in the full network) of the removed vessel a lumped outlet stands for.
    pub removed_root: Option<u32>,
}

impl Windkessel {
    /// Total resistance R_T = R1 + R2.
    pub fn total_resistance(&self) -> f64 {
        self.r1_pa_s_m3 + self.r2_pa_s_m3
    }
}

/// R1 of a rescaled Windkessel is capped at this fraction of its R_T (as in the source data),
/// so that R2 stays positive.
pub const R1_CAP_FRACTION: f64 = 0.9;

/// (R1, R2) of a Windkessel whose total resistance becomes `total` and whose R1 would become
/// `r1` (Pa s/m^3): R1 capped at [`R1_CAP_FRACTION`] of the total, R2 the rest. The one place
/// of this rule for every f64 rescaling (patient scaling, truncation, the classical inverse).
pub fn capped_resistances(r1: f64, total: f64) -> (f64, f64) {
    let r1 = r1.min(R1_CAP_FRACTION * total);
    (r1, total - r1)
}

/// A named point.
#[derive(Debug, Clone, PartialEq)]
pub struct Site {
    /// Name.
    pub name: String,
    /// Vessel index.
    pub vessel: usize,
    /// xi = x / L.
    pub xi: f64,
}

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

/// The tube law of a tree with its global constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LawKind {
    /// Reymond 2009 law.
    Reymond(crate::tube_law::ReymondConstants),
    /// Linear elastic law with the external pressure, Pa.
    Elastic {
        /// External pressure, Pa.
        external_pressure_pa: f64,
    },
}

/// A validated arterial network.
#[derive(Debug, Clone, PartialEq)]
pub struct Tree {
    /// Identifier.
    pub id: String,
    /// Description.
    pub description: String,
    /// Provenance.
    pub source: String,
    /// Blood.
    pub blood: Blood,
    /// Velocity profile.
    pub profile: Profile,
    /// Tube law.
    pub law: LawKind,
    /// Venous pressure behind every Windkessel, Pa.
    pub venous_pressure_pa: f64,
    /// Vessels in file order.
    pub vessels: Vec<Vessel>,
    /// Windkessel outlets.
    pub windkessels: Vec<Windkessel>,
    /// Named sites.
    pub sites: Vec<Site>,
    /// Inflow at the inlet.
    pub inflow: Inflow,
    /// Index of the inlet vessel.
    pub inlet_vessel: usize,
    /// Inflow file name as written in the tree file (kept for round trips).
    pub inflow_file: String,
    nodes: Vec<Node>,
    proximal_node: Vec<usize>,
    distal_node: Vec<usize>,
    order: Vec<usize>,
}

fn positive(vessel: u32, field: &'static str, value: f64) -> Result<(), TreeError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(TreeError::VesselValue {
            vessel,
            field,
            value,
            expected: "must be a positive finite number",
        })
    }
}

fn positive_item(item: &str, field: &'static str, value: f64) -> Result<(), TreeError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(TreeError::Value {
            item: item.to_string(),
            field,
            value,
            expected: "must be a positive finite number",
        })
    }
}

impl Tree {
    /// Loads a tree file; its inflow file is resolved relative to the tree file's folder.
    pub fn load(path: &Path) -> Result<Self, TreeError> {
        let read = |p: &Path| {
            std::fs::read_to_string(p).map_err(|source| TreeError::Io {
                path: p.to_path_buf(),
                source,
            })
        };
        let text = read(path)?;
        let origin = path.display().to_string();
        let spec = parse_spec(&origin, &text)?;
        let inflow_path = path.parent().unwrap_or(Path::new(".")).join(&spec.inflow.file);
        let inflow = Inflow::from_csv(&inflow_path.display().to_string(), &read(&inflow_path)?)?;
        Self::from_spec(spec, inflow)
    }

    /// A built-in tree by id (`reymond96`, `boileau_cca`, ...) or, failing that, a file path.
    pub fn named_or_file(name: &str) -> Result<Self, TreeError> {
        match builtin::builtin(name) {
            Some(t) => t,
            None => Self::load(Path::new(name)),
        }
    }

    /// Validates a parsed spec and builds the junction topology.
    pub fn from_spec(spec: TreeSpec, inflow: Inflow) -> Result<Self, TreeError> {
        if spec.schema_version != SCHEMA_VERSION {
            return Err(TreeError::SchemaVersion {
                origin: spec.id.clone(),
                found: spec.schema_version,
                supported: SCHEMA_VERSION,
            });
        }
        positive_item("[blood]", "density_kg_m3", spec.blood.density_kg_m3)?;
        positive_item("[blood]", "viscosity_pa_s", spec.blood.viscosity_pa_s)?;
        positive_item("[profile]", "alpha", spec.profile.alpha)?;
        if !(spec.profile.gamma.is_finite() && spec.profile.gamma > -2.0) {
            return Err(TreeError::Value {
                item: "[profile]".into(),
                field: "gamma",
                value: spec.profile.gamma,
                expected: "must be finite and > -2",
            });
        }
        if !spec.venous_pressure_pa.is_finite() {
            return Err(TreeError::Value {
                item: "tree".into(),
                field: "venous_pressure_pa",
                value: spec.venous_pressure_pa,
                expected: "must be finite",
            });
        }
        let law = match spec.tube_law {
            TubeLawSpec::Reymond {
                a,
                b,
                p_m_pa,
                p_w_pa,
                p_ref_pa,
            } => {
                positive_item("[tube_law]", "a", a)?;
                if !(b.is_finite() && b >= 0.0) {
                    return Err(TreeError::Value {
                        item: "[tube_law]".into(),
                        field: "b",
                        value: b,
                        expected: "must be finite and >= 0",
                    });
                }
                positive_item("[tube_law]", "p_w_pa", p_w_pa)?;
                for (f, v) in [("p_m_pa", p_m_pa), ("p_ref_pa", p_ref_pa)] {
                    if !v.is_finite() {
                        return Err(TreeError::Value {
                            item: "[tube_law]".into(),
                            field: f,
                            value: v,
                            expected: "must be finite",
                        });
                    }
                }
                LawKind::Reymond(crate::tube_law::ReymondConstants {
                    a,
                    b,
                    p_m_pa,
                    p_w_pa,
                    p_ref_pa,
                })
            }
            TubeLawSpec::Elastic { external_pressure_pa } => LawKind::Elastic { external_pressure_pa },
        };
        let mut index = std::collections::HashMap::new();
        for (i, v) in spec.vessels.iter().enumerate() {
            if index.insert(v.id, i).is_some() {
                return Err(TreeError::DuplicateVessel { vessel: v.id });
            }
        }
        let mut vessels = Vec::with_capacity(spec.vessels.len());
        for v in &spec.vessels {
            positive(v.id, "length_m", v.length_m)?;
            positive(v.id, "radius_proximal_m", v.radius_proximal_m)?;
            positive(v.id, "radius_distal_m", v.radius_distal_m)?;
            let wall = match law {
                LawKind::Reymond(_) => {
                    let pwv = v.pwv_m_s.ok_or(TreeError::MissingWall {
                        vessel: v.id,
                        field: "pwv_m_s",
                        law: "reymond",
                    })?;
                    positive(v.id, "pwv_m_s", pwv)?;
                    Wall::Reymond { pwv_m_s: pwv }
                }
                LawKind::Elastic { .. } => {
                    let e = v.youngs_modulus_pa.ok_or(TreeError::MissingWall {
                        vessel: v.id,
                        field: "youngs_modulus_pa",
                        law: "elastic",
                    })?;
                    let h = v.wall_thickness_m.ok_or(TreeError::MissingWall {
                        vessel: v.id,
                        field: "wall_thickness_m",
                        law: "elastic",
                    })?;
                    positive(v.id, "youngs_modulus_pa", e)?;
                    positive(v.id, "wall_thickness_m", h)?;
                    Wall::Elastic {
                        youngs_modulus_pa: e,
                        wall_thickness_m: h,
                    }
                }
            };
            let mut daughters = Vec::with_capacity(v.daughters.len());
            for d in &v.daughters {
                let di = *index.get(d).ok_or(TreeError::UnknownDaughter {
                    vessel: v.id,
                    daughter: *d,
                })?;
                if di == index[&v.id] {
                    return Err(TreeError::Cycle { vessel: v.id });
                }
                if !daughters.contains(&di) {
                    daughters.push(di);
                }
            }
            vessels.push(Vessel {
                id: v.id,
                name: v.name.clone(),
                length_m: v.length_m,
                radius_proximal_m: v.radius_proximal_m,
                radius_distal_m: v.radius_distal_m,
                wall,
                daughters,
            });
        }
        let inlet_vessel = *index.get(&spec.inlet_vessel).ok_or(TreeError::UnknownVessel {
            item: "inlet_vessel".into(),
            vessel: spec.inlet_vessel,
        })?;
        let mut windkessels = Vec::with_capacity(spec.windkessels.len());
        for w in &spec.windkessels {
            let item = format!("windkessel on vessel {}", w.vessel);
            let vi = *index.get(&w.vessel).ok_or(TreeError::UnknownVessel {
                item: item.clone(),
                vessel: w.vessel,
            })?;
            positive_item(&item, "r1_pa_s_m3", w.r1_pa_s_m3)?;
            positive_item(&item, "r2_pa_s_m3", w.r2_pa_s_m3)?;
            positive_item(&item, "c_m3_pa", w.c_m3_pa)?;
            windkessels.push(Windkessel {
                vessel: vi,
                name: w.name.clone(),
                r1_pa_s_m3: w.r1_pa_s_m3,
                r2_pa_s_m3: w.r2_pa_s_m3,
                c_m3_pa: w.c_m3_pa,
                removed_root: w.removed_root,
            });
        }
        let mut sites = Vec::with_capacity(spec.sites.len());
        for s in &spec.sites {
            let item = format!("site '{}'", s.name);
            let vi = *index.get(&s.vessel).ok_or(TreeError::UnknownVessel {
                item: item.clone(),
                vessel: s.vessel,
            })?;
            if !(0.0..=1.0).contains(&s.xi) {
                return Err(TreeError::Value {
                    item,
                    field: "xi",
                    value: s.xi,
                    expected: "must lie in [0, 1]",
                });
            }
            sites.push(Site {
                name: s.name.clone(),
                vessel: vi,
                xi: s.xi,
            });
        }
        let mut tree = Tree {
            id: spec.id.clone(),
            description: spec.description.clone(),
            source: spec.source.clone(),
            blood: Blood {
                density_kg_m3: spec.blood.density_kg_m3,
                viscosity_pa_s: spec.blood.viscosity_pa_s,
            },
            profile: Profile {
                alpha: spec.profile.alpha,
                gamma: spec.profile.gamma,
            },
            law,
            venous_pressure_pa: spec.venous_pressure_pa,
            vessels,
            windkessels,
            sites,
            inflow,
            inlet_vessel,
            inflow_file: spec.inflow.file.clone(),
            nodes: Vec::new(),
            proximal_node: Vec::new(),
            distal_node: Vec::new(),
            order: Vec::new(),
        };
        tree.build_topology()?;
        Ok(tree)
    }

    fn build_topology(&mut self) -> Result<(), TreeError> {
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

    /// Junctions and end points.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Node at the proximal end of vessel `i`.
    pub fn proximal_node(&self, i: usize) -> usize {
        self.proximal_node[i]
    }

    /// Node at the distal end of vessel `i`.
    pub fn distal_node(&self, i: usize) -> usize {
        self.distal_node[i]
    }

    /// Vessel indices in topological order (every vessel after all its parents), inlet first.
    pub fn topological_order(&self) -> &[usize] {
        &self.order
    }

    /// Parents of vessel `i` (the incoming vessels of its proximal node).
    pub fn parents(&self, i: usize) -> &[usize] {
        &self.nodes[self.proximal_node[i]].incoming
    }

    /// Index of the vessel with file id `id`.
    pub fn vessel_index(&self, id: u32) -> Option<usize> {
        self.vessels.iter().position(|v| v.id == id)
    }

    /// A named site.
    pub fn site(&self, name: &str) -> Result<&Site, TreeError> {
        self.sites
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| TreeError::UnknownSite {
                name: name.to_string(),
                tree: self.id.clone(),
                known: self
                    .sites
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// Total vessel length, m.
    pub fn total_length_m(&self) -> f64 {
        self.vessels.iter().map(|v| v.length_m).sum()
    }

    /// The tree back in its file form (for writing derived trees).
    pub fn to_spec(&self) -> TreeSpec {
        let tube_law = match self.law {
            LawKind::Reymond(c) => TubeLawSpec::Reymond {
                a: c.a,
                b: c.b,
                p_m_pa: c.p_m_pa,
                p_w_pa: c.p_w_pa,
                p_ref_pa: c.p_ref_pa,
            },
            LawKind::Elastic { external_pressure_pa } => TubeLawSpec::Elastic { external_pressure_pa },
        };
        let vessels = self
            .vessels
            .iter()
            .map(|v| {
                let (pwv, e, h) = match v.wall {
                    Wall::Reymond { pwv_m_s } => (Some(pwv_m_s), None, None),
                    Wall::Elastic {
                        youngs_modulus_pa,
                        wall_thickness_m,
                    } => (None, Some(youngs_modulus_pa), Some(wall_thickness_m)),
                };
                VesselSpec {
                    id: v.id,
                    name: v.name.clone(),
                    length_m: v.length_m,
                    radius_proximal_m: v.radius_proximal_m,
                    radius_distal_m: v.radius_distal_m,
                    pwv_m_s: pwv,
                    youngs_modulus_pa: e,
                    wall_thickness_m: h,
                    daughters: v.daughters.iter().map(|&d| self.vessels[d].id).collect(),
                }
            })
            .collect();
        TreeSpec {
            schema_version: SCHEMA_VERSION,
            id: self.id.clone(),
            description: self.description.clone(),
            source: self.source.clone(),
            inlet_vessel: self.vessels[self.inlet_vessel].id,
            venous_pressure_pa: self.venous_pressure_pa,
            inflow: spec::InflowSpec {
                file: self.inflow_file.clone(),
            },
            blood: spec::BloodSpec {
                density_kg_m3: self.blood.density_kg_m3,
                viscosity_pa_s: self.blood.viscosity_pa_s,
            },
            profile: spec::ProfileSpec {
                alpha: self.profile.alpha,
                gamma: self.profile.gamma,
            },
            tube_law,
            sites: self
                .sites
                .iter()
                .map(|s| SiteSpec {
                    name: s.name.clone(),
                    vessel: self.vessels[s.vessel].id,
                    xi: s.xi,
                })
                .collect(),
            vessels,
            windkessels: self
                .windkessels
                .iter()
                .map(|w| WindkesselSpec {
                    vessel: self.vessels[w.vessel].id,
                    name: w.name.clone(),
                    r1_pa_s_m3: w.r1_pa_s_m3,
                    r2_pa_s_m3: w.r2_pa_s_m3,
                    c_m3_pa: w.c_m3_pa,
                    removed_root: w.removed_root,
                })
                .collect(),
        }
    }
}

/// Parses tree TOML text into its spec, with errors that name the origin and the field.
pub fn parse_spec(origin: &str, text: &str) -> Result<TreeSpec, TreeError> {
    toml::from_str(text).map_err(|e| TreeError::Parse {
        origin: origin.to_string(),
        message: e.to_string(),
    })
}

//! Particle state as a structure of arrays.
//!
//! Three kinds of particle, as in ISPH with dummy boundaries (Shao & Lo 2003; Ma & Zhou 2009):
//! * **fluid** particles carry the flow;
//! * **wall** particles lie on a solid boundary; their pressure is an unknown of the pressure
//!   equation with the Neumann condition of seed Eq. 5, and they carry an outward normal
//!   (pointing out of the water, into the solid);
//! * **dummy** particles fill two to four layers behind the wall so that kernel sums and
//!   interpolations near the wall have full support; each is tied to one wall particle (its
//!   parent) and its pressure is extrapolated from it.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u8)]
pub enum Kind {
    Fluid = 0,
    Wall = 1,
    Dummy = 2,
}

/// The particle cloud. All columns have the same length; index i is one particle in all.
#[derive(Debug, Default, Serialize, Deserialize)]
pub struct Particles {
    /// Position, m.
    pub pos: Vec<[f64; 2]>,
    /// Velocity, m/s (walls and dummies: the wall's velocity).
    pub vel: Vec<[f64; 2]>,
    /// Pressure, Pa (relative to the atmosphere).
    pub p: Vec<f64>,
    /// Volume the particle stands for, m² (per unit depth).
    pub vol: Vec<f64>,
    pub kind: Vec<Kind>,
    /// Outward unit normal of the boundary (wall particles and, copied, their dummies);
    /// zero for fluid.
    pub normal: Vec<[f64; 2]>,
    /// For a wall particle, its distance behind the wall surface along the normal, m (the
    /// water may come no closer to it); zero for others.
    pub surface_offset: Vec<f64>,
    /// For a dummy, the index of its wall particle; for others, the particle itself.
    pub parent: Vec<u32>,
    /// Whether the particle was on the free surface in the last step (fluid only).
    pub free_surface: Vec<bool>,
    /// Initial particle spacing Δx, m.
    pub dx: f64,
    /// The wall and dummy particles that move with the piston wave maker (empty without one).
    pub piston: Vec<u32>,
}

/// `clone_from` column by column, so that copying into an existing cloud (the step's roll-back
/// copy, a restored state) reuses its buffers instead of allocating new ones (a derived
/// `Clone` would replace them).
impl Clone for Particles {
    fn clone(&self) -> Self {
        let mut c = Self::default();
        c.clone_from(self);
        c
    }

    fn clone_from(&mut self, s: &Self) {
        // exhaustive, so a new column cannot be forgotten here
        let Self {
            pos,
            vel,
            p,
            vol,
            kind,
            normal,
            surface_offset,
            parent,
            free_surface,
            dx,
            piston,
        } = self;
        pos.clone_from(&s.pos);
        vel.clone_from(&s.vel);
        p.clone_from(&s.p);
        vol.clone_from(&s.vol);
        kind.clone_from(&s.kind);
        normal.clone_from(&s.normal);
        surface_offset.clone_from(&s.surface_offset);
        parent.clone_from(&s.parent);
        free_surface.clone_from(&s.free_surface);
        *dx = s.dx;
        piston.clone_from(&s.piston);
    }
}

impl Particles {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    pub fn push(&mut self, kind: Kind, pos: [f64; 2], vol: f64, normal: [f64; 2], parent: u32) {
        self.pos.push(pos);
        self.vel.push([0.0; 2]);
        self.p.push(0.0);
        self.vol.push(vol);
        self.kind.push(kind);
        self.normal.push(normal);
        self.surface_offset.push(0.0);
        self.parent.push(parent);
        self.free_surface.push(false);
    }

    pub fn count(&self, kind: Kind) -> usize {
        self.kind.iter().filter(|&&k| k == kind).count()
    }

    /// Indices of the fluid particles.
    pub fn fluid(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.len()).filter(|&i| self.kind[i] == Kind::Fluid)
    }

    /// Whether particle `i` is a wall or dummy particle of a slanted wall (neither horizontal
    /// nor vertical: a slope other than 90°), whose layers do not continue the water's lattice.
    pub fn on_slanted_wall(&self, i: usize) -> bool {
        let n = self.normal[i];
        self.kind[i] != Kind::Fluid && (n[0] * n[1]).abs() > 1e-9
    }

    /// Total fluid area (volume per unit depth), m².
    pub fn fluid_area(&self) -> f64 {
        self.fluid().map(|i| self.vol[i]).sum()
    }
}

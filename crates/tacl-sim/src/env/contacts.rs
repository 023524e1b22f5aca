//! Contacts after a policy step's last physics step: the feet's forces
//! (filtered contact, stumbles, feet on edges) and the penalised bodies that
//! touch the terrain.

use super::context::Shared;
use super::state::EnvState;

/// What the contacts of a step tell the rewards.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Contacts {
    /// One bit per penalised body in contact with more than 0.1 N.
    pub penalised_hit: u32,
    /// A foot with horizontal force above 4x its vertical force.
    pub stumble: bool,
    /// Feet in (filtered) contact on an edge cell.
    pub feet_on_edge: u32,
}

impl EnvState {
    /// Reads the contacts and updates the filtered foot contacts.
    pub(crate) fn contacts(&mut self, sh: &Shared) -> Contacts {
        let l = sh.layout;
        let mut foot_force = [[0.0f64; 3]; 4];
        let mut penalised_hit = 0u32;
        for (ci, con) in self.data.contact().iter().enumerate() {
            let (g1, g2) = (con.geom[0] as usize, con.geom[1] as usize);
            let (robot_geom, sign) = if g1 == l.terrain_geom {
                (g2, 1.0)
            } else {
                (g1, -1.0)
            };
            let f = self.data.contact_force(ci);
            let fr = &con.frame;
            let fw = [
                sign * (f[0] * fr[0] + f[1] * fr[3] + f[2] * fr[6]),
                sign * (f[0] * fr[1] + f[1] * fr[4] + f[2] * fr[7]),
                sign * (f[0] * fr[2] + f[1] * fr[5] + f[2] * fr[8]),
            ];
            let foot = l.geom_foot[robot_geom];
            if foot >= 0 {
                for (acc, x) in foot_force[foot as usize].iter_mut().zip(fw) {
                    *acc += x;
                }
            } else if l.geom_penalised[robot_geom] >= 0
                && (fw[0] * fw[0] + fw[1] * fw[1] + fw[2] * fw[2]).sqrt() > 0.1
            {
                penalised_hit |= 1 << l.geom_penalised[robot_geom];
            }
        }
        let mut stumble = false;
        for (k, f) in foot_force.iter().enumerate() {
            let contact = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt() > 2.0;
            self.contact_filt[k] = contact || self.last_contact[k];
            self.last_contact[k] = contact;
            stumble |= f[0].hypot(f[1]) > 4.0 * f[2].abs();
        }
        let mut feet_on_edge = 0;
        let foot_pos = self.data.geom_xpos();
        for k in 0..4 {
            let p = foot_pos[l.foot_geom[k]];
            if self.contact_filt[k] && edge_at(sh, p[0], p[1]) {
                feet_on_edge += 1;
            }
        }
        Contacts {
            penalised_hit,
            stumble,
            feet_on_edge,
        }
    }
}

/// Whether the cell under world (x, y) is an edge of the terrain.
fn edge_at(sh: &Shared, x: f64, y: f64) -> bool {
    sh.map
        .nearest_cell(x as f32, y as f32)
        .is_some_and(|(ix, iy)| sh.edge.get(ix, iy))
}

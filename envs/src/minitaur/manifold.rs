//! Bullet's persistent contact manifold, for the rail contact
//! (`rail_manifold=bullet`, `docs/fidelity.md`, session 24).
//!
//! Bullet keeps a pair's contact points from step to step
//! (`btPersistentManifold`): each point holds its position on either body, in
//! that body's frame, and the contact normal **in the world frame**, as the
//! narrow phase found it. Each step the points are refreshed: their world
//! positions follow the bodies, and their distance is measured along the stored
//! world normal, which does not turn with the bodies. A point is dropped when
//! that distance exceeds the contact breaking threshold (1.1 mm here) or the two
//! positions drift apart along the contact plane by more than it; a point the
//! narrow phase finds again (within that on the first body) replaces its stored
//! one, normal and all, and the narrow phase finds a box pair's points only
//! where the boxes overlap.
//!
//! The reference's rail plates and inboard upper links are coplanar boxes. In
//! the air a point's stored normal stays right, the link slides along the
//! plate, and the points carry no force. On the ground the chassis rolls and
//! pitches (a tenth of a radian), so a point kept while the link slides
//! measures that slide along a tilted normal: a penetration of a
//! tenth of a millimetre, 100-1,000 N, and friction that stops the hip. That is
//! the reference's rail braking, measured in `reference/scripts/session24/
//! rail_manifold.py`: in its forced steps the manifold distance is -0.05 to
//! -0.07 mm (p50) where a fresh query gives 0.003 mm or less, with the stored
//! normal 3.5-6 degrees off the fresh one; held in the air, 0.00 degrees and no
//! force.
//!
//! Here the same bookkeeping runs in a rapier contact-modification hook on the
//! pairs of an upper link and a rail plate: rapier finds the fresh contacts
//! (with contact recycling off, every step), the hook keeps Bullet's points and
//! hands the solver those instead, with their distances along their stored
//! normals less their distances when found (see `Point::solver_distance`).

use std::collections::BTreeMap;
use std::sync::Mutex;

use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

/// Bullet's contact breaking threshold for the rail pairs (m): the distance
/// and the drift along the contact plane past which a stored point is dropped,
/// and how close a new point must come to a stored one to replace it. Bullet
/// scales its 0.02 by a shape's angular motion disc (the link box's half
/// length, 0.055 m), so 1.1 mm: in the reference's walk no rail point drifts
/// further than 1.109 mm (`reference/scripts/session24/rail_manifold.py`).
pub const BREAKING_THRESHOLD: f32 = 0.0011;
/// A Bullet manifold holds at most four points.
const MAX_POINTS: usize = 4;
/// How far apart (m) rapier's fresh points may be and still count as found:
/// Bullet's box pairs report points where the boxes overlap, and the
/// reference's coplanar faces lie within a few micrometres; this model's
/// plates, in the fixed rail contact (`rail_clearance=0.000038`), sit 8 um
/// from the links (`RAIL_TOUCH` in [`super::robot`] is the same 10 um).
pub const FOUND_WITHIN: f32 = 1e-5;
/// The default of how much closer (m) than found along its stored normal a
/// point must be to count as stale ([`PersistentRailContacts::stale_colliders`];
/// `rail_stale_depth`): 1 um, above f32 noise at these coordinates (0.01 um).
pub const STALE_DEPTH: f64 = 1e-6;

/// One stored contact point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct Point {
    /// On collider 1's body, in that body's frame.
    local1: [f32; 3],
    /// On collider 2's body, in that body's frame.
    local2: [f32; 3],
    /// World-frame normal from collider 1 toward collider 2, as found.
    normal: [f32; 3],
    /// The distance along it when found (m).
    found: f32,
}

fn vec(a: [f32; 3]) -> Vector {
    Vector::new(a[0], a[1], a[2])
}

fn arr(v: Vector) -> [f32; 3] {
    [v.x, v.y, v.z]
}

impl Point {
    /// World positions on either body, and the distance along the stored
    /// normal (negative: penetration).
    fn refresh(&self, pose1: &Pose, pose2: &Pose) -> (Vector, Vector, f32) {
        let p1 = pose1.transform_point(vec(self.local1));
        let p2 = pose2.transform_point(vec(self.local2));
        (p1, p2, (p2 - p1).dot(vec(self.normal)))
    }

    /// The distance the solver gets: how much closer along the stored normal
    /// the point has come since it was found. Bullet's chains give a rail
    /// contact no mobility along its true normal, so a point as found carries
    /// no force there (held in the air: none in any step), whatever its small
    /// overlap; here the joints do give way, and the found distance is taken
    /// off so that only the stored normal's tilt pushes.
    fn solver_distance(&self, pose1: &Pose, pose2: &Pose) -> f32 {
        self.refresh(pose1, pose2).2 - self.found
    }
}

/// The stored points of every rail pair: a rapier [`PhysicsHooks`] whose
/// `modify_solver_contacts` keeps them, Bullet's way.
#[derive(Debug, Default)]
pub struct PersistentRailContacts {
    /// The rail plates' colliders; a pair of one of these and an upper link's
    /// collider is handled (the upper links' colliders carry the hook flag).
    rails: Vec<ColliderHandle>,
    /// Per pair (collider 1, collider 2), its points, in a
    /// `BTreeMap` so that saving is ordered. A `Mutex` because a hook is
    /// called through `&self`; one thread steps a robot, so it is never
    /// contended.
    points: Mutex<BTreeMap<Key, Vec<Point>>>,
}

/// A pair's key: collider 1's and collider 2's handles as (index, generation).
type Key = [u32; 4];

fn key(c1: ColliderHandle, c2: ColliderHandle) -> Key {
    let ((i1, g1), (i2, g2)) = (c1.into_raw_parts(), c2.into_raw_parts());
    [i1, g1, i2, g2]
}

/// What [`PersistentRailContacts::save`] writes.
type Saved = Vec<(Key, Vec<Point>)>;

impl PersistentRailContacts {
    /// Handles the pairs of an upper link and one of `rails`.
    pub fn new(rails: Vec<ColliderHandle>) -> Self {
        Self { rails, points: Mutex::default() }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, BTreeMap<Key, Vec<Point>>> {
        // A panic while locked leaves consistent data (each update is whole).
        self.points.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// How many points are stored, over every pair (for tests).
    pub fn stored_points(&self) -> usize {
        self.lock().values().map(Vec::len).sum()
    }

    /// The upper links' colliders (the pairs' non-rail sides) whose pair holds
    /// a point more than `depth` (m) closer along its stored normal than when
    /// found, at the bodies' current poses: where Bullet's solver would push
    /// on the link.
    pub fn stale_colliders(&self, bodies: &RigidBodySet, colliders: &ColliderSet, depth: f32) -> Vec<ColliderHandle> {
        let pose = |c: ColliderHandle| {
            let body = colliders.get(c)?.parent()?;
            Some(*bodies.get(body)?.position())
        };
        let mut out = Vec::new();
        for (&k, points) in self.lock().iter() {
            let (c1, c2) = (ColliderHandle::from_raw_parts(k[0], k[1]), ColliderHandle::from_raw_parts(k[2], k[3]));
            let (Some(pose1), Some(pose2)) = (pose(c1), pose(c2)) else { continue };
            if points.iter().any(|p| p.solver_distance(&pose1, &pose2) < -depth) {
                out.push(if self.rails.contains(&c1) { c2 } else { c1 });
            }
        }
        out
    }

    /// The stored points as bytes (part of a robot's physics state).
    pub fn save(&self) -> Vec<u8> {
        let saved: Saved = self.lock().iter().map(|(k, v)| (*k, v.clone())).collect();
        bincode::serde::encode_to_vec(&saved, bincode::config::standard()).expect("stored points always serialise")
    }

    /// Restores what [`PersistentRailContacts::save`] wrote at the start of
    /// `bytes`; returns how many bytes it used.
    pub fn load(&self, bytes: &[u8]) -> Result<usize, String> {
        let limits = bincode::config::standard().with_limit::<{ 1 << 20 }>();
        let (saved, used): (Saved, usize) =
            bincode::serde::decode_from_slice(bytes, limits).map_err(|e| format!("rail contact points: {e}"))?;
        let finite = saved
            .iter()
            .flat_map(|(_, v)| v)
            .all(|p| p.local1.iter().chain(&p.local2).chain(&p.normal).chain([&p.found]).all(|x| x.is_finite()));
        if !finite || saved.iter().any(|(_, v)| v.len() > MAX_POINTS) {
            return Err("rail contact points: not a Bullet manifold (more than 4 points, or not finite)".into());
        }
        *self.lock() = saved.into_iter().collect();
        Ok(used)
    }
}

impl PhysicsHooks for PersistentRailContacts {
    fn modify_solver_contacts(&self, ctx: &mut ContactModificationContext) {
        let (c1, c2) = (ctx.collider1, ctx.collider2);
        if !(self.rails.contains(&c1) || self.rails.contains(&c2)) {
            return;
        }
        let (Some(b1), Some(b2)) = (ctx.rigid_body1, ctx.rigid_body2) else {
            return;
        };
        let (Some(body1), Some(body2)) = (ctx.bodies.get(b1), ctx.bodies.get(b2)) else {
            return;
        };
        let (pose1, pose2) = (*body1.position(), *body2.position());
        let Some(m) = ctx.rigid_mut() else {
            return;
        };
        let key = key(c1, c2);
        let mut map = self.lock();
        let stored = map.entry(key).or_default();
        // Refresh: drop points too far apart along their normal or across it.
        stored.retain(|p| {
            let (p1, p2, d) = p.refresh(&pose1, &pose2);
            let across = (p2 - p1) - vec(p.normal) * d;
            d <= BREAKING_THRESHOLD && across.length() <= BREAKING_THRESHOLD
        });
        // The narrow phase's points where the boxes touch (within
        // FOUND_WITHIN) replace the stored
        // point nearest on body 1 (within the threshold), or join them; a full
        // manifold gives up its shallowest point.
        let normal = *m.normal;
        for sc in m.solver_contacts.iter().filter(|sc| sc.dist <= FOUND_WITHIN) {
            let new = Point {
                local1: arr(pose1.inverse_transform_point(sc.anchor1)),
                local2: arr(pose2.inverse_transform_point(sc.anchor2)),
                normal: arr(normal),
                found: sc.dist,
            };
            let near = stored
                .iter()
                .enumerate()
                .map(|(i, p)| (i, vec(p.local1).distance(vec(new.local1))))
                .filter(|&(_, d)| d < BREAKING_THRESHOLD)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _)| i);
            match near {
                Some(i) => stored[i] = new,
                None if stored.len() < MAX_POINTS => stored.push(new),
                None => {
                    let shallowest = (0..stored.len())
                        .max_by(|&a, &b| {
                            let da = stored[a].solver_distance(&pose1, &pose2);
                            let db = stored[b].solver_distance(&pose1, &pose2);
                            da.total_cmp(&db)
                        })
                        .unwrap_or(0);
                    stored[shallowest] = new;
                }
            }
        }
        if stored.is_empty() {
            // Nothing overlaps and nothing is kept: rapier's own (speculative)
            // contacts stay.
            return;
        }
        // The solver gets the stored points, deepest first, as many as rapier
        // has solver contacts to carry them (each solver contact names one of
        // the manifold's points for its warm start), along the deepest point's
        // normal; each one's distance is its own along its own normal, less
        // its distance when found.
        let mut order: Vec<(f32, usize)> =
            stored.iter().enumerate().map(|(i, p)| (p.solver_distance(&pose1, &pose2), i)).collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let slots = m.solver_contacts.len().min(order.len());
        if slots == 0 {
            return;
        }
        *m.normal = vec(stored[order[0].1].normal);
        for (sc, &(d, i)) in m.solver_contacts.iter_mut().zip(&order) {
            let (p1, p2, _) = stored[i].refresh(&pose1, &pose2);
            sc.anchor1 = p1;
            sc.anchor2 = p2;
            sc.dist = d;
        }
        m.solver_contacts.truncate(slots);
    }
}

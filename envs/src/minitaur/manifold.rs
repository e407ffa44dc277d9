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

/// Where the hook takes a step's fresh points from (`rail_point_source`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PointSource {
    /// rapier's solver contacts (its manifold reduced to at most four points,
    /// separated ones within the prediction distance included) within
    /// `found_within`, matched to a stored point on collider 1: session 24's
    /// bookkeeping.
    #[default]
    Solver,
    /// Bullet's box-box detector (`btBoxBoxDetector`): every point of the
    /// full clipped contact polygon that overlaps (within `found_within`), the
    /// deepest and three more spread around the polygon's centre when there are
    /// more than four (`cullPoints2`), matched to a stored point on the rail's
    /// side (Bullet's body A is the plate), and a full manifold giving up the
    /// point whose loss leaves the largest area, never the deepest
    /// (`sortCachedPoints`). Session 26 found the solver contacts missing the
    /// points where a link's edge crosses the plate's edge, where the
    /// reference's walk-TG points go stale (`pmtg-fidelity rail-replay`).
    Bullet,
}

impl PointSource {
    /// The `rail_point_source` choice of this name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "solver" => Some(Self::Solver),
            "bullet" => Some(Self::Bullet),
            _ => None,
        }
    }
}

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
    /// How far apart (m) a fresh point may be and still count as found
    /// ([`FOUND_WITHIN`] in the robot).
    found_within: f32,
    /// Where fresh points come from.
    source: PointSource,
    /// Record each pair's deepest solver distance at the step's own poses
    /// (`rail_stale_test=in_step`), for [`PersistentRailContacts::stale_in_step`].
    record_in_step: bool,
    /// Per pair, its kept points' smallest solver distance (m) in the last
    /// step's narrow phase, after the update: what Bullet's solver sees.
    in_step: Mutex<BTreeMap<Key, f32>>,
}

/// A pair's key: collider 1's and collider 2's handles as (index, generation).
type Key = [u32; 4];

fn key(c1: ColliderHandle, c2: ColliderHandle) -> Key {
    let ((i1, g1), (i2, g2)) = (c1.into_raw_parts(), c2.into_raw_parts());
    [i1, g1, i2, g2]
}

/// The two colliders of a pair's key ([`key`]'s inverse).
fn handles(k: &Key) -> (ColliderHandle, ColliderHandle) {
    (ColliderHandle::from_raw_parts(k[0], k[1]), ColliderHandle::from_raw_parts(k[2], k[3]))
}

/// The smallest solver distance of a pair's kept `points` at the bodies'
/// current poses; `None` if it has none or a collider or body is gone.
fn deepest_now(bodies: &RigidBodySet, colliders: &ColliderSet, k: &Key, points: &[Point]) -> Option<f32> {
    let pose = |c: ColliderHandle| {
        let body = colliders.get(c)?.parent()?;
        Some(*bodies.get(body)?.position())
    };
    let (c1, c2) = handles(k);
    let (pose1, pose2) = (pose(c1)?, pose(c2)?);
    points.iter().map(|p| p.solver_distance(&pose1, &pose2)).reduce(f32::min)
}

/// What [`PersistentRailContacts::save`] writes.
type Saved = Vec<(Key, Vec<Point>)>;

impl PersistentRailContacts {
    /// Handles the pairs of an upper link and one of `rails`.
    pub fn new(rails: Vec<ColliderHandle>, source: PointSource) -> Self {
        Self::with_found_within(rails, source, FOUND_WITHIN)
    }

    /// The same, with fresh points counting as found within `found_within` (m).
    pub fn with_found_within(rails: Vec<ColliderHandle>, source: PointSource, found_within: f32) -> Self {
        Self { rails, points: Mutex::default(), found_within, source, record_in_step: false, in_step: Mutex::default() }
    }

    /// Also record each pair's deepest point at the step's own poses
    /// (`rail_stale_test=in_step`; part of the saved state then).
    #[must_use]
    pub fn recording_in_step(mut self) -> Self {
        self.record_in_step = true;
        self
    }

    fn lock_in_step(&self) -> std::sync::MutexGuard<'_, BTreeMap<Key, f32>> {
        self.in_step.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Forgets the last step's record; the robot calls it before each step, so
    /// a pair the narrow phase no longer visits counts as not stale.
    pub fn begin_step(&self) {
        if self.record_in_step {
            self.lock_in_step().clear();
        }
    }

    /// The upper links' colliders whose pair, in the last step's narrow phase
    /// after its update, held a point more than `depth` (m) closer along its
    /// stored normal than when found: the step in which Bullet's solver pushes,
    /// tested at that step's poses (`rail_stale_test=in_step`), where
    /// [`PersistentRailContacts::stale_colliders`] tests the bodies' poses
    /// after the step.
    pub fn stale_in_step(&self, depth: f32) -> Vec<ColliderHandle> {
        self.lock_in_step().iter().filter(|&(_, &d)| d < -depth).map(|(k, _)| self.link_of(k)).collect()
    }

    /// A pair's upper link: its collider that is not a rail plate.
    fn link_of(&self, k: &Key) -> ColliderHandle {
        let (c1, c2) = handles(k);
        if self.rails.contains(&c1) { c2 } else { c1 }
    }

    /// [`PersistentRailContacts::stale_in_step`] run `lead` of a physics step
    /// ahead (`rail_stale_lead`, 0-1): of each pair the last step's narrow phase
    /// visited, its deepest kept point's distance blended from the step's own
    /// poses (weight `1 - lead`) to the bodies' poses after the step (weight
    /// `lead`). At 0 it is the in-step test; at 1 the after-step test
    /// ([`PersistentRailContacts::stale_colliders`]) on the visited pairs.
    pub fn stale_ahead(
        &self,
        bodies: &RigidBodySet,
        colliders: &ColliderSet,
        depth: f32,
        lead: f32,
    ) -> Vec<ColliderHandle> {
        if lead == 0.0 {
            return self.stale_in_step(depth);
        }
        let points = self.lock();
        let mut out = Vec::new();
        for (k, &in_step) in self.lock_in_step().iter() {
            let after = points.get(k).and_then(|kept| deepest_now(bodies, colliders, k, kept)).unwrap_or(in_step);
            if (1.0 - lead) * in_step + lead * after < -depth {
                out.push(self.link_of(k));
            }
        }
        out
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, BTreeMap<Key, Vec<Point>>> {
        // A panic while locked leaves consistent data (each update is whole).
        self.points.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The rail plates' colliders.
    pub fn rails(&self) -> &[ColliderHandle] {
        &self.rails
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
        self.lock()
            .iter()
            .filter(|&(k, points)| deepest_now(bodies, colliders, k, points).is_some_and(|d| d < -depth))
            .map(|(k, _)| self.link_of(k))
            .collect()
    }

    /// The stored points as bytes (part of a robot's physics state).
    pub fn save(&self) -> Vec<u8> {
        let saved: Saved = self.lock().iter().map(|(k, v)| (*k, v.clone())).collect();
        let mut out =
            bincode::serde::encode_to_vec(&saved, bincode::config::standard()).expect("stored points always serialise");
        if self.record_in_step {
            let rec: Vec<(Key, f32)> = self.lock_in_step().iter().map(|(k, d)| (*k, *d)).collect();
            out.extend(bincode::serde::encode_to_vec(&rec, bincode::config::standard()).expect("a record serialises"));
        }
        out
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
        if !self.record_in_step {
            return Ok(used);
        }
        let (rec, more): (Vec<(Key, f32)>, usize) = bincode::serde::decode_from_slice(&bytes[used..], limits)
            .map_err(|e| format!("rail contact in-step record: {e}"))?;
        if rec.iter().any(|(_, d)| !d.is_finite()) {
            return Err("rail contact in-step record: not finite".into());
        }
        *self.lock_in_step() = rec.into_iter().collect();
        Ok(used + more)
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
        let colliders = ctx.colliders;
        let Some(m) = ctx.rigid_mut() else {
            return;
        };
        let key = key(c1, c2);
        let rail2 = self.rails.contains(&c2);
        let mut map = self.lock();
        let stored = map.entry(key).or_default();
        // Refresh: drop points too far apart along their normal or across it.
        stored.retain(|p| {
            let (p1, p2, d) = p.refresh(&pose1, &pose2);
            let across = (p2 - p1) - vec(p.normal) * d;
            d <= BREAKING_THRESHOLD && across.length() <= BREAKING_THRESHOLD
        });
        // The narrow phase's points where the boxes touch (within
        // `found_within`) replace the stored point nearest them (within the
        // threshold), or join them; a full manifold gives up one point.
        let normal = *m.normal;
        let fresh: Vec<(Vector, Vector, f32)> = match self.source {
            PointSource::Solver => m
                .solver_contacts
                .iter()
                .filter(|sc| sc.dist <= self.found_within)
                .map(|sc| (sc.anchor1, sc.anchor2, sc.dist))
                .collect(),
            PointSource::Bullet => {
                let (Some(co1), Some(co2)) = (colliders.get(c1), colliders.get(c2)) else {
                    return;
                };
                let skins = co1.contact_skin() + co2.contact_skin();
                let (cp1, cp2) = (*co1.position(), *co2.position());
                let all: Vec<(Vector, Vector, f32)> = m
                    .manifold
                    .points
                    .iter()
                    .map(|p| (cp1.transform_point(p.local_p1), cp2.transform_point(p.local_p2), p.dist - skins))
                    .filter(|p| p.2 <= self.found_within)
                    .collect();
                cull_points(all, normal)
            }
        };
        // Bullet's body A, on which a new point is matched to a stored one.
        let on_a = |p: &Point| if self.source == PointSource::Bullet && rail2 { p.local2 } else { p.local1 };
        for (w1, w2, dist) in fresh {
            let new = Point {
                local1: arr(pose1.inverse_transform_point(w1)),
                local2: arr(pose2.inverse_transform_point(w2)),
                normal: arr(normal),
                found: dist,
            };
            let near = stored
                .iter()
                .enumerate()
                .map(|(i, p)| (i, vec(on_a(p)).distance(vec(on_a(&new)))))
                .filter(|&(_, d)| d < BREAKING_THRESHOLD)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _)| i);
            match near {
                Some(i) => stored[i] = new,
                None if stored.len() < MAX_POINTS => stored.push(new),
                None if self.source == PointSource::Bullet => {
                    let i = replaced_by_area(stored, &new, &pose1, &pose2, on_a);
                    stored[i] = new;
                }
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
        if self.record_in_step {
            self.lock_in_step().insert(key, order[0].0);
        }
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

/// Bullet's `cullPoints2`: at most four of `points` (world on 1, world on 2,
/// distance), the deepest and those nearest three directions spread evenly
/// around the polygon's centre on the contact plane.
fn cull_points(points: Vec<(Vector, Vector, f32)>, normal: Vector) -> Vec<(Vector, Vector, f32)> {
    if points.len() <= MAX_POINTS {
        return points;
    }
    let (u, v) = normal.any_orthonormal_pair();
    let n = points.len() as f32;
    let centre = points.iter().fold(Vector::ZERO, |c, p| c + p.0) / n;
    let angles: Vec<f32> = points
        .iter()
        .map(|p| {
            let d = p.0 - centre;
            d.dot(v).atan2(d.dot(u))
        })
        .collect();
    let deepest = (0..points.len()).min_by(|&a, &b| points[a].2.total_cmp(&points[b].2)).unwrap_or(0);
    let a0 = angles[deepest];
    let mut chosen = vec![deepest];
    for j in 1..MAX_POINTS {
        let mut a = a0 + j as f32 * std::f32::consts::TAU / MAX_POINTS as f32;
        if a > std::f32::consts::PI {
            a -= std::f32::consts::TAU;
        }
        let best = (0..points.len()).filter(|i| !chosen.contains(i)).min_by(|&x, &y| {
            let diff = |i: usize| {
                let d = (angles[i] - a).abs();
                if d > std::f32::consts::PI { std::f32::consts::TAU - d } else { d }
            };
            diff(x).total_cmp(&diff(y))
        });
        if let Some(b) = best {
            chosen.push(b);
        }
    }
    chosen.into_iter().map(|i| points[i]).collect()
}

/// Bullet's `sortCachedPoints`: which of a full manifold's points `new`
/// replaces, the one whose loss leaves the four (with `new`) spanning the
/// largest area on body A, never the deepest unless `new` is deeper.
fn replaced_by_area(
    stored: &[Point],
    new: &Point,
    pose1: &Pose,
    pose2: &Pose,
    on_a: impl Fn(&Point) -> [f32; 3],
) -> usize {
    let depth = |p: &Point| p.solver_distance(pose1, pose2);
    let deepest = (0..stored.len()).min_by(|&a, &b| depth(&stored[a]).total_cmp(&depth(&stored[b])));
    let keep = deepest.filter(|&i| depth(&stored[i]) < depth(new));
    let area = |q: [Vector; 4]| {
        let a = (q[0] - q[1]).cross(q[2] - q[3]).length_squared();
        let b = (q[0] - q[2]).cross(q[1] - q[3]).length_squared();
        let c = (q[0] - q[3]).cross(q[1] - q[2]).length_squared();
        a.max(b).max(c)
    };
    let pts: Vec<Vector> = stored.iter().map(|p| vec(on_a(p))).collect();
    (0..stored.len())
        .filter(|&i| Some(i) != keep)
        .max_by(|&x, &y| {
            let quad = |i: usize| {
                let mut q = [vec(on_a(new)); 4];
                let mut k = 1;
                for (j, p) in pts.iter().enumerate() {
                    if j != i && k < 4 {
                        q[k] = *p;
                        k += 1;
                    }
                }
                area(q)
            };
            quad(x).total_cmp(&quad(y)).then(y.cmp(&x))
        })
        .unwrap_or(0)
}

/// One box of [`replay_rail_contacts`]: its half extents (m), and whether it
/// is a rail plate (the other boxes are upper links).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplayBox {
    /// Half extents along the box's axes (m).
    pub half_extents: [f32; 3],
    /// A rail plate (else an upper link).
    pub rail: bool,
}

/// What [`replay_rail_contacts`] found in one physics step, per box (the
/// entries of rail boxes stay empty).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReplayStep {
    /// A link box whose pair holds a point more than the depth closer along
    /// its stored normal than when found (the stale trigger's test).
    pub stale: Vec<bool>,
    /// Points stored over the link box's pairs.
    pub points: Vec<usize>,
    /// The smallest solver distance (m) of those points (`f32::INFINITY`: none).
    pub deepest: Vec<f32>,
    /// Each of those points: its world position on the rail and on the link,
    /// its stored normal (world, from the first collider toward the second),
    /// its solver distance and its distance when found.
    pub kept: Vec<Vec<[f32; 11]>>,
}

/// Runs this model's Bullet-style rail points on given motion: every box a
/// body of its own, set to its pose of each step (`poses[step][box]`: x, y,
/// z, then the rotation's quaternion x, y, z, w) before
/// the step, with no gravity and no velocity, in a world with this model's
/// contact settings (`prediction_distance` m, contact recycling off). So the
/// reference's recorded poses can be replayed through rapier's narrow phase
/// and this bookkeeping, and the steps where its points go stale set beside
/// the reference's forced steps (`reference/scripts/session26/rail_poses.py`,
/// `pmtg-fidelity rail-replay`). The solver's pushes are undone by the next
/// step's poses; the stale test is the robot's `rail_stale_test=in_step`, at
/// the step's own poses. Fresh points
/// count as found within `found_within` (m; the robot's [`FOUND_WITHIN`] is
/// for its plates 8 um off the links, the reference's are coplanar).
pub fn replay_rail_contacts(
    boxes: &[ReplayBox],
    poses: &[Vec<[f32; 7]>],
    depth: f32,
    source: PointSource,
    found_within: f32,
    prediction_distance: f32,
    dt: f32,
) -> Result<Vec<ReplayStep>, String> {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    world.integration_parameters.dt = dt;
    world.integration_parameters.normalized_prediction_distance = prediction_distance;
    world.integration_parameters.contact_recycling = false;
    let mut bodies = Vec::with_capacity(boxes.len());
    let mut colliders = Vec::with_capacity(boxes.len());
    for b in boxes {
        let h = b.half_extents;
        let collider = ColliderBuilder::cuboid(h[0], h[1], h[2]).active_hooks(if b.rail {
            ActiveHooks::empty()
        } else {
            ActiveHooks::MODIFY_SOLVER_CONTACTS
        });
        let (body, c) = world.insert(RigidBodyBuilder::dynamic().can_sleep(false), collider);
        bodies.push(body);
        colliders.push(c);
    }
    let rails: Vec<ColliderHandle> = boxes.iter().zip(&colliders).filter(|(b, _)| b.rail).map(|(_, &c)| c).collect();
    let hook = PersistentRailContacts::with_found_within(rails, source, found_within).recording_in_step();
    let place = |world: &mut PhysicsWorld, step: &[Pose]| {
        for (&h, pose) in bodies.iter().zip(step) {
            if let Some(b) = world.bodies.get_mut(h) {
                b.set_position(*pose, true);
                b.set_linvel(Vector::ZERO, true);
                b.set_angvel(Vector::ZERO, true);
            }
        }
    };
    let mut out = Vec::with_capacity(poses.len());
    for (k, step) in poses.iter().enumerate() {
        if step.len() != boxes.len() {
            return Err(format!("step {k}: {} poses for {} boxes", step.len(), boxes.len()));
        }
        let step: Vec<Pose> = step
            .iter()
            .map(|p| {
                let q = Rotation::from_xyzw(p[3], p[4], p[5], p[6]);
                Pose::from_parts(Vector::new(p[0], p[1], p[2]), q.normalize())
            })
            .collect();
        let step = &step[..];
        place(&mut world, step);
        hook.begin_step();
        world.step_with_events(&hook, &());
        let stale = hook.stale_in_step(depth);
        let mut row = ReplayStep {
            stale: colliders.iter().map(|c| stale.contains(c)).collect(),
            points: vec![0; boxes.len()],
            deepest: vec![f32::INFINITY; boxes.len()],
            kept: vec![Vec::new(); boxes.len()],
        };
        let pose = |c: ColliderHandle| colliders.iter().position(|&x| x == c).map(|i| (i, step[i]));
        for (k, pts) in hook.lock().iter() {
            let (c1, c2) = handles(k);
            let (Some((i1, p1)), Some((i2, p2))) = (pose(c1), pose(c2)) else { continue };
            let link = if boxes[i1].rail { i2 } else { i1 };
            row.points[link] += pts.len();
            for p in pts {
                let d = p.solver_distance(&p1, &p2);
                row.deepest[link] = row.deepest[link].min(d);
                let (w1, w2, _) = p.refresh(&p1, &p2);
                let (on_rail, on_link, sign) = if boxes[i1].rail { (w1, w2, 1.0) } else { (w2, w1, -1.0) };
                let n = vec(p.normal) * sign;
                row.kept[link].push([
                    on_rail.x, on_rail.y, on_rail.z, on_link.x, on_link.y, on_link.z, n.x, n.y, n.z, d, p.found,
                ]);
            }
        }
        out.push(row);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::{MAX_POINTS, Point, PointSource, ReplayBox, cull_points, replaced_by_area, replay_rail_contacts};
    use rapier3d::prelude::*;

    const PLATE: ReplayBox = ReplayBox { half_extents: [0.17, 0.005, 0.02], rail: true };
    const LINK: ReplayBox = ReplayBox { half_extents: [0.055, 0.005, 0.005], rail: false };

    /// A link face to face with a plate (gap `gap` m, negative: overlap),
    /// held for `steps` physics steps, the link turned in the plate's plane
    /// by `yaw` rad so that its ends cross the plate's edges differently.
    fn held(gap: f32, yaw: f32, steps: usize, source: PointSource, found_within: f32) -> Vec<super::ReplayStep> {
        let (s, c) = (yaw / 2.0).sin_cos();
        // The link about the plate's normal (y): quaternion (0, sin, 0, cos).
        let link = [0.05, 0.01 + gap, 0.015, 0.0, s, 0.0, c];
        let plate = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let poses = vec![vec![link, plate]; steps];
        replay_rail_contacts(&[LINK, PLATE], &poses, 1e-6, source, found_within, 0.002, 0.002).unwrap()
    }

    #[test]
    fn a_held_overlapping_link_keeps_at_most_four_points_and_never_goes_stale() {
        for source in [PointSource::Solver, PointSource::Bullet] {
            let rows = held(-2e-6, 0.3, 50, source, 0.0);
            assert!(rows.iter().all(|r| !r.stale[0]), "{source:?}: stale while nothing moves");
            assert!(rows.iter().all(|r| (1..=MAX_POINTS).contains(&r.points[0])), "{source:?}: {:?}", rows[49].points);
            // Each kept point sits where it was found.
            assert!(rows[49].deepest[0].abs() < 1e-7, "{source:?}: {}", rows[49].deepest[0]);
        }
    }

    #[test]
    fn the_bullet_source_keeps_only_overlapping_points_as_bullets_box_detector_does() {
        // 1 um apart: rapier's solver contacts count within 10 um, Bullet finds nothing.
        let solver = held(1e-6, 0.3, 10, PointSource::Solver, 1e-5);
        let bullet = held(1e-6, 0.3, 10, PointSource::Bullet, 0.0);
        assert!(solver[9].points[0] > 0);
        assert_eq!(bullet[9].points[0], 0);
        // Overlapping, both find points.
        assert!(held(-2e-6, 0.3, 10, PointSource::Bullet, 0.0)[9].points[0] > 0);
    }

    #[test]
    fn the_stale_lead_blends_the_in_step_record_towards_the_poses_after_the_step() {
        // A link 2 um into a plate, found at 0 um: 2 um stale at the poses
        // after the step, against an in-step record of 0.5 um.
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let b_link = bodies.insert(RigidBodyBuilder::fixed());
        let b_rail = bodies.insert(RigidBodyBuilder::fixed());
        let link = colliders.insert_with_parent(ColliderBuilder::cuboid(0.05, 0.005, 0.005), b_link, &mut bodies);
        let rail = colliders.insert_with_parent(ColliderBuilder::cuboid(0.17, 0.005, 0.02), b_rail, &mut bodies);
        let hook = super::PersistentRailContacts::new(vec![rail], PointSource::Solver).recording_in_step();
        let k = super::key(link, rail);
        // On the link at its origin, on the rail 2 um beyond it along the
        // normal (+y from link to rail): the rail's point lies inside the link.
        let point = Point { local1: [0.0, 0.0, 0.0], local2: [0.0, -2e-6, 0.0], normal: [0.0, 1.0, 0.0], found: 0.0 };
        hook.lock().insert(k, vec![point]);
        hook.lock_in_step().insert(k, -0.5e-6);
        let stale = |depth: f32, lead: f32| hook.stale_ahead(&bodies, &colliders, depth, lead);
        assert_eq!(stale(1e-6, 0.0), hook.stale_in_step(1e-6));
        assert!(stale(1e-6, 0.0).is_empty(), "0.5 um in the step is not 1 um stale");
        assert_eq!(stale(1e-6, 1.0), vec![link], "2 um after the step");
        assert_eq!(stale(1e-6, 1.0), hook.stale_colliders(&bodies, &colliders, 1e-6));
        // Blended: 0.5 (1 - lead) + 2 lead um; over 1 um from lead 1/3.
        assert!(stale(1e-6, 0.25).is_empty());
        assert_eq!(stale(1e-6, 0.5), vec![link]);
        // A pair the step did not visit is not tested.
        hook.lock_in_step().clear();
        assert!(stale(0.0, 1.0).is_empty());
    }

    #[test]
    fn the_in_step_record_survives_a_save_and_a_load() {
        let (link, rail) = (ColliderHandle::from_raw_parts(3, 0), ColliderHandle::from_raw_parts(7, 0));
        let hook = super::PersistentRailContacts::new(vec![rail], PointSource::Solver).recording_in_step();
        hook.lock_in_step().insert(super::key(link, rail), -5e-6);
        assert_eq!(hook.stale_in_step(1e-6), vec![link]);
        assert!(hook.stale_in_step(1e-5).is_empty());
        let bytes = hook.save();
        let back = super::PersistentRailContacts::new(vec![rail], PointSource::Solver).recording_in_step();
        assert_eq!(back.load(&bytes).unwrap(), bytes.len());
        assert_eq!(back.stale_in_step(1e-6), vec![link]);
        // A hook without the record reads only the points, and one with it
        // refuses bytes without the record.
        let plain = super::PersistentRailContacts::new(vec![rail], PointSource::Solver);
        assert!(plain.load(&bytes).unwrap() < bytes.len());
        assert!(back.load(&plain.save()).is_err());
        back.begin_step();
        assert!(back.stale_in_step(0.0).is_empty(), "a step begins with no record");
    }

    #[test]
    fn bullets_culling_keeps_the_deepest_and_spreads_the_others() {
        let n = Vector::new(0.0, 1.0, 0.0);
        // Six points on a ring in the contact plane (x, z), the fourth deepest.
        let pts: Vec<(Vector, Vector, f32)> = (0..6)
            .map(|i| {
                let a = i as f32 * std::f32::consts::TAU / 6.0;
                let p = Vector::new(a.cos(), 0.0, a.sin()) * 0.01;
                (p, p, if i == 3 { -5e-6 } else { -1e-6 })
            })
            .collect();
        let kept = cull_points(pts.clone(), n);
        assert_eq!(kept.len(), MAX_POINTS);
        assert!(kept.iter().any(|p| p.2 == -5e-6), "the deepest is kept");
        let mut uniq = kept.iter().map(|p| (p.0.x * 1e6) as i64 * 1000 + (p.0.z * 1e6) as i64).collect::<Vec<_>>();
        uniq.sort_unstable();
        uniq.dedup();
        assert_eq!(uniq.len(), MAX_POINTS, "four different points");
        assert_eq!(cull_points(pts[..3].to_vec(), n).len(), 3, "up to four pass untouched");
    }

    #[test]
    fn a_full_manifold_gives_up_the_point_that_leaves_the_largest_area_never_the_deepest() {
        let id = Pose::IDENTITY;
        let at = |x: f32, z: f32, found: f32| Point {
            local1: [x, 0.0, z],
            local2: [x, 0.0, z],
            normal: [0.0, 1.0, 0.0],
            found,
        };
        // A square of four, the first deepest (stored 5 um closer than found);
        // a new point beside the second corner.
        let mut stored = vec![at(0.0, 0.0, 5e-6), at(0.01, 0.0, 0.0), at(0.01, 0.01, 0.0), at(0.0, 0.01, 0.0)];
        let new = at(0.0105, -0.0005, 0.0);
        let i = replaced_by_area(&stored, &new, &id, &id, |p| p.local1);
        assert_eq!(i, 1, "the corner beside the new point goes");
        // Were the new point beside the deepest, the deepest still stays.
        let near_deepest = at(-0.0005, -0.0005, 0.0);
        assert_ne!(replaced_by_area(&stored, &near_deepest, &id, &id, |p| p.local1), 0);
        // Unless the new point is the deeper one.
        stored[0].found = 0.0;
        let deeper = Point { found: 1e-5, ..near_deepest };
        assert_eq!(replaced_by_area(&stored, &deeper, &id, &id, |p| p.local1), 0);
    }
}

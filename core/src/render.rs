//! Frames drawn without a display or a GPU: a small z-buffered software
//! rasteriser for the scenes the environments describe ([`crate::Env::scene`]).
//!
//! A [`Scene`] is a camera and a list of coloured shapes in world
//! coordinates (z up): boxes, cylinders, cones, spheres, a checkerboard
//! floor and screen-width polylines. [`rasterize`] turns it into RGB8 pixels,
//! row-major from the top-left, with flat shading from one fixed light. It is
//! deterministic: the same scene gives the same bytes.

use crate::error::EnvError;

/// Smallest frame side (pixels).
pub const MIN_SIDE: u32 = 16;
/// Largest frame side (pixels).
pub const MAX_SIDE: u32 = 1920;
/// Most pixels in one Render response, over all its frames (12 MiB of RGB).
pub const MAX_PIXELS: u64 = 4 * 1024 * 1024;

/// An RGB colour.
pub type Rgb = [u8; 3];

/// A point or direction in world coordinates (m, z up).
pub type V3 = [f64; 3];

/// How the camera maps camera space to the frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// A pinhole with this vertical field of view (degrees).
    Perspective { fov_y_deg: f64 },
    /// Parallel rays; the frame spans `2 * half_height` metres vertically.
    Orthographic { half_height: f64 },
}

/// A camera at `eye` looking at `target`, `up` roughly up in the frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub eye: V3,
    pub target: V3,
    pub up: V3,
    pub projection: Projection,
}

/// What a scene holds.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A box with its centre, orientation quaternion `[x, y, z, w]` and half extents.
    Box { center: V3, rotation: [f64; 4], half: V3 },
    /// A cylinder from `a` to `b`.
    Cylinder { a: V3, b: V3, radius: f64 },
    /// A cone with its base centre, tip and base radius.
    Cone { base: V3, tip: V3, radius: f64 },
    /// A sphere.
    Sphere { center: V3, radius: f64 },
    /// A square checkerboard of `2 * tiles_each_way` tiles a side, centred on
    /// `center` (snapped to the tile grid, so the pattern stays put in the
    /// world as the centre moves), at height `z`; the item's colour and this one alternate.
    Checker { center: [f64; 2], z: f64, tile: f64, tiles_each_way: u32, other: Rgb },
    /// Connected line segments, `width_px` pixels wide whatever the distance, unlit.
    Polyline { points: Vec<V3>, width_px: f64 },
}

/// A shape and its colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    pub shape: Shape,
    pub color: Rgb,
}

/// A camera, a background and what to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub camera: Camera,
    pub background: Rgb,
    pub items: Vec<Item>,
}

impl Scene {
    /// An empty scene.
    pub fn new(camera: Camera, background: Rgb) -> Self {
        Self { camera, background, items: Vec::new() }
    }

    /// Adds one shape.
    pub fn add(&mut self, shape: Shape, color: Rgb) -> &mut Self {
        self.items.push(Item { shape, color });
        self
    }

    /// Adds an arrow from `from` to `to` (a cylinder and a cone head).
    pub fn arrow(&mut self, from: V3, to: V3, radius: f64, color: Rgb) -> &mut Self {
        let d = sub(to, from);
        let len = norm(d);
        if len < 1e-9 {
            return self;
        }
        let head = (4.0 * radius).min(0.4 * len);
        let neck = add(from, scale(d, (len - head) / len));
        self.add(Shape::Cylinder { a: from, b: neck, radius }, color);
        self.add(Shape::Cone { base: neck, tip: to, radius: 2.2 * radius }, color)
    }
}

/// One drawn frame: `rgb` holds `width * height * 3` bytes, row-major from the top-left.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

/// Checks a requested frame size: each side within [`MIN_SIDE`, `MAX_SIDE`].
pub fn check_size(width: u32, height: u32) -> Result<(), EnvError> {
    for (field, v) in [("width", width), ("height", height)] {
        if !(MIN_SIDE..=MAX_SIDE).contains(&v) {
            return Err(EnvError::InvalidArgument {
                field: field.into(),
                reason: format!("{v} pixels is outside the allowed range [{MIN_SIDE}, {MAX_SIDE}]"),
            });
        }
    }
    Ok(())
}

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
fn unit(a: V3) -> V3 {
    let n = norm(a);
    if n > 0.0 { scale(a, 1.0 / n) } else { [0.0, 0.0, 1.0] }
}

/// Rotates `v` by the unit quaternion `q = [x, y, z, w]`.
pub fn rotate(q: [f64; 4], v: V3) -> V3 {
    let (u, w) = ([q[0], q[1], q[2]], q[3]);
    let t = scale(cross(u, v), 2.0);
    add(add(v, scale(t, w)), cross(u, t))
}

/// Two unit vectors perpendicular to `d` and to each other.
fn perpendiculars(d: V3) -> (V3, V3) {
    let d = unit(d);
    let helper = if d[2].abs() < 0.9 { [0.0, 0.0, 1.0] } else { [1.0, 0.0, 0.0] };
    let e1 = unit(cross(d, helper));
    (e1, cross(d, e1))
}

/// A world-space triangle with its colour (shaded by its normal).
type Tri = ([V3; 3], Rgb);

/// Sides of the polygons that approximate round shapes.
const ROUND_SIDES: usize = 12;

fn tessellate(item: &Item, out: &mut Vec<Tri>) {
    let c = item.color;
    let quad = |out: &mut Vec<Tri>, a: V3, b: V3, cc: V3, d: V3, col: Rgb| {
        out.push(([a, b, cc], col));
        out.push(([a, cc, d], col));
    };
    match &item.shape {
        Shape::Box { center, rotation, half } => {
            let corner =
                |sx: f64, sy: f64, sz: f64| add(*center, rotate(*rotation, [sx * half[0], sy * half[1], sz * half[2]]));
            let v: Vec<V3> = (0..8)
                .map(|i| {
                    let s = |bit: usize| if i & bit != 0 { 1.0 } else { -1.0 };
                    corner(s(1), s(2), s(4))
                })
                .collect();
            for [a, b, cc, d] in [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]] {
                quad(out, v[a], v[b], v[cc], v[d], c);
            }
        }
        Shape::Cylinder { a, b, radius } => {
            let (e1, e2) = perpendiculars(sub(*b, *a));
            let ring = |p: V3, k: usize| {
                let t = std::f64::consts::TAU * k as f64 / ROUND_SIDES as f64;
                add(p, add(scale(e1, radius * t.cos()), scale(e2, radius * t.sin())))
            };
            for k in 0..ROUND_SIDES {
                let (a0, a1, b0, b1) = (ring(*a, k), ring(*a, k + 1), ring(*b, k), ring(*b, k + 1));
                quad(out, a0, a1, b1, b0, c);
                out.push(([*a, a1, a0], c));
                out.push(([*b, b0, b1], c));
            }
        }
        Shape::Cone { base, tip, radius } => {
            let (e1, e2) = perpendiculars(sub(*tip, *base));
            let ring = |k: usize| {
                let t = std::f64::consts::TAU * k as f64 / ROUND_SIDES as f64;
                add(*base, add(scale(e1, radius * t.cos()), scale(e2, radius * t.sin())))
            };
            for k in 0..ROUND_SIDES {
                out.push(([ring(k), ring(k + 1), *tip], c));
                out.push(([*base, ring(k + 1), ring(k)], c));
            }
        }
        Shape::Sphere { center, radius } => {
            let (rings, sides) = (ROUND_SIDES / 2, ROUND_SIDES);
            let p = |i: usize, k: usize| {
                let th = std::f64::consts::PI * i as f64 / rings as f64;
                let ph = std::f64::consts::TAU * k as f64 / sides as f64;
                add(*center, scale([th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()], *radius))
            };
            for i in 0..rings {
                for k in 0..sides {
                    quad(out, p(i, k), p(i + 1, k), p(i + 1, k + 1), p(i, k + 1), c);
                }
            }
        }
        Shape::Checker { center, z, tile, tiles_each_way, other } => {
            let n = i64::from(*tiles_each_way);
            let (i0, j0) = ((center[0] / tile).floor() as i64, (center[1] / tile).floor() as i64);
            for i in (i0 - n)..(i0 + n) {
                for j in (j0 - n)..(j0 + n) {
                    let col = if (i + j).rem_euclid(2) == 0 { c } else { *other };
                    let (x0, y0) = (i as f64 * tile, j as f64 * tile);
                    let (x1, y1) = (x0 + tile, y0 + tile);
                    quad(out, [x0, y0, *z], [x1, y0, *z], [x1, y1, *z], [x0, y1, *z], col);
                }
            }
        }
        Shape::Polyline { .. } => {}
    }
}

/// Camera space: x right, y up, z forward (depth).
struct View {
    eye: V3,
    right: V3,
    up: V3,
    fwd: V3,
    projection: Projection,
    w: f64,
    h: f64,
    /// Pixels per unit of x/z (perspective) or per metre (orthographic).
    focal: f64,
}

/// Closest depth drawn with a perspective camera (m).
const NEAR: f64 = 0.01;

impl View {
    fn new(cam: &Camera, width: u32, height: u32) -> Self {
        let fwd = unit(sub(cam.target, cam.eye));
        let right = unit(cross(fwd, cam.up));
        let up = cross(right, fwd);
        let (w, h) = (f64::from(width), f64::from(height));
        let focal = match cam.projection {
            Projection::Perspective { fov_y_deg } => (h / 2.0) / (fov_y_deg.to_radians() / 2.0).tan(),
            Projection::Orthographic { half_height } => (h / 2.0) / half_height,
        };
        Self { eye: cam.eye, right, up, fwd, projection: cam.projection, w, h, focal }
    }

    fn to_camera(&self, p: V3) -> V3 {
        let d = sub(p, self.eye);
        [dot(d, self.right), dot(d, self.up), dot(d, self.fwd)]
    }

    fn perspective(&self) -> bool {
        matches!(self.projection, Projection::Perspective { .. })
    }

    /// Screen x, y and the depth key (larger is nearer) of a camera-space point.
    fn project(&self, c: V3) -> [f64; 3] {
        if self.perspective() {
            let q = 1.0 / c[2];
            [self.w / 2.0 + c[0] * q * self.focal, self.h / 2.0 - c[1] * q * self.focal, q]
        } else {
            [self.w / 2.0 + c[0] * self.focal, self.h / 2.0 - c[1] * self.focal, -c[2]]
        }
    }

    /// Clips a camera-space polygon (at most 4 corners) against the near
    /// plane (perspective only); at most 5 corners come back.
    fn clip(&self, poly: &[V3]) -> Poly {
        let mut out = Poly { v: [[0.0; 3]; 6], n: 0 };
        if !self.perspective() {
            out.v[..poly.len()].copy_from_slice(poly);
            out.n = poly.len();
            return out;
        }
        for (i, &a) in poly.iter().enumerate() {
            let b = poly[(i + 1) % poly.len()];
            let (ina, inb) = (a[2] >= NEAR, b[2] >= NEAR);
            if ina {
                out.push(a);
            }
            if ina != inb {
                let t = (NEAR - a[2]) / (b[2] - a[2]);
                out.push(add(a, scale(sub(b, a), t)));
            }
        }
        out
    }
}

/// A clipped polygon, on the stack (one per triangle drawn).
struct Poly {
    v: [V3; 6],
    n: usize,
}

impl Poly {
    fn push(&mut self, p: V3) {
        self.v[self.n] = p;
        self.n += 1;
    }
    fn points(&self) -> &[V3] {
        &self.v[..self.n]
    }
}

struct Canvas {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
    depth: Vec<f64>,
}

/// Twice the signed area of the screen triangle `a`, `b`, `(x, y)`.
fn edge(a: [f64; 3], b: [f64; 3], x: f64, y: f64) -> f64 {
    (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
}

impl Canvas {
    /// Fills the screen triangle `p` (x, y, depth key) with `color`, depth-tested.
    fn triangle(&mut self, p: [[f64; 3]; 3], color: Rgb) {
        let area = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
        if area.abs() < 1e-12 || !area.is_finite() {
            return;
        }
        let min = |k: usize| p.iter().map(|v| v[k]).fold(f64::INFINITY, f64::min);
        let max = |k: usize| p.iter().map(|v| v[k]).fold(f64::NEG_INFINITY, f64::max);
        let x0 = min(0).floor().max(0.0) as usize;
        let y0 = min(1).floor().max(0.0) as usize;
        let x1 = (max(0).ceil().min(self.w as f64)) as usize;
        let y1 = (max(1).ceil().min(self.h as f64)) as usize;
        // Per row, each barycentric weight is linear in x: only the span where
        // all three can be >= 0 (widened by a pixel each way; the exact test
        // below decides) is scanned, not the whole bounding box.
        let slope = |a: [f64; 3], b: [f64; 3]| -(b[1] - a[1]) / area;
        let (a0, a1) = (slope(p[1], p[2]), slope(p[2], p[0]));
        let a2 = -(a0 + a1);
        for y in y0..y1 {
            let py = y as f64 + 0.5;
            let (c0, c1) = (edge(p[1], p[2], 0.0, py) / area, edge(p[2], p[0], 0.0, py) / area);
            let c2 = 1.0 - c0 - c1;
            let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
            for (a, c) in [(a0, c0), (a1, c1), (a2, c2)] {
                if a > 0.0 {
                    lo = lo.max(-c / a);
                } else if a < 0.0 {
                    hi = hi.min(-c / a);
                } else if c < 0.0 {
                    hi = f64::NEG_INFINITY;
                }
            }
            if lo.is_nan() || hi.is_nan() || lo > hi {
                continue;
            }
            let from = ((lo - 1.5).floor().max(x0 as f64)) as usize;
            let to = ((hi + 1.5).ceil().min(x1 as f64)) as usize;
            for x in from..to.max(from) {
                self.pixel(&p, area, x, y, color);
            }
        }
    }

    /// The exact coverage test and depth test of pixel `(x, y)` for the
    /// screen triangle `p` of signed area `area`: the one decision both the
    /// row-span scan and a full scan make.
    fn pixel(&mut self, p: &[[f64; 3]; 3], area: f64, x: usize, y: usize, color: Rgb) {
        let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
        let w0 = edge(p[1], p[2], px, py) / area;
        let w1 = edge(p[2], p[0], px, py) / area;
        let w2 = 1.0 - w0 - w1;
        if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
            return;
        }
        let z = w0 * p[0][2] + w1 * p[1][2] + w2 * p[2][2];
        let i = y * self.w + x;
        if z > self.depth[i] {
            self.depth[i] = z;
            self.rgb[3 * i..3 * i + 3].copy_from_slice(&color);
        }
    }
}

/// Direction towards the light (world), and the share of ambient light.
const LIGHT: V3 = [0.35, -0.45, 0.82];
const AMBIENT: f64 = 0.45;

fn shade(color: Rgb, normal: V3) -> Rgb {
    let l = dot(unit(normal), unit(LIGHT)).abs();
    let k = AMBIENT + (1.0 - AMBIENT) * l;
    color.map(|c| (f64::from(c) * k).round().clamp(0.0, 255.0) as u8)
}

/// Draws `scene` into a `width` x `height` frame (sizes already checked).
pub fn rasterize(scene: &Scene, width: u32, height: u32) -> Frame {
    let view = View::new(&scene.camera, width, height);
    let (w, h) = (width as usize, height as usize);
    let mut canvas = Canvas { w, h, rgb: scene.background.repeat(w * h), depth: vec![f64::NEG_INFINITY; w * h] };
    let mut tris = Vec::new();
    for item in &scene.items {
        tris.clear();
        tessellate(item, &mut tris);
        for (t, color) in &tris {
            let color = shade(*color, cross(sub(t[1], t[0]), sub(t[2], t[0])));
            let cam = t.map(|p| view.to_camera(p));
            let poly = view.clip(&cam);
            if poly.n < 3 {
                continue;
            }
            let mut s = [[0.0; 3]; 6];
            for (s, &c) in s.iter_mut().zip(poly.points()) {
                *s = view.project(c);
            }
            for k in 1..poly.n - 1 {
                canvas.triangle([s[0], s[k], s[k + 1]], color);
            }
        }
        if let Shape::Polyline { points, width_px } = &item.shape {
            for seg in points.windows(2) {
                let clipped = view.clip(&[view.to_camera(seg[0]), view.to_camera(seg[1])]);
                // A segment clipped to the near plane comes back as two or three points.
                let cam = clipped.points();
                if cam.len() < 2 {
                    continue;
                }
                let (a, b) = (view.project(cam[0]), view.project(cam[1]));
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let len = (dx * dx + dy * dy).sqrt().max(1e-9);
                let (nx, ny) = (-dy / len * width_px / 2.0, dx / len * width_px / 2.0);
                let corner = |p: [f64; 3], s: f64| [p[0] + s * nx, p[1] + s * ny, p[2]];
                let q = [corner(a, 1.0), corner(b, 1.0), corner(b, -1.0), corner(a, -1.0)];
                canvas.triangle([q[0], q[1], q[2]], item.color);
                canvas.triangle([q[0], q[2], q[3]], item.color);
            }
        }
    }
    Frame { width, height, rgb: canvas.rgb }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(projection: Projection) -> Camera {
        Camera { eye: [0.0, -3.0, 1.0], target: [0.0, 0.0, 0.0], up: [0.0, 0.0, 1.0], projection }
    }

    #[test]
    fn a_box_in_front_of_the_camera_covers_the_centre_and_not_the_corners() {
        let mut s = Scene::new(camera(Projection::Perspective { fov_y_deg: 45.0 }), [255, 255, 255]);
        s.add(Shape::Box { center: [0.0; 3], rotation: [0.0, 0.0, 0.0, 1.0], half: [0.3; 3] }, [200, 0, 0]);
        let f = rasterize(&s, 64, 48);
        assert_eq!(f.rgb.len(), 64 * 48 * 3);
        let px = |x: usize, y: usize| &f.rgb[3 * (y * 64 + x)..3 * (y * 64 + x) + 3];
        assert!(px(32, 24)[0] > 80 && px(32, 24)[1] == 0, "{:?}", px(32, 24));
        assert_eq!(px(0, 0), [255, 255, 255]);
        assert_eq!(px(63, 47), [255, 255, 255]);
    }

    #[test]
    fn the_nearer_shape_wins_whatever_the_drawing_order() {
        for flip in [false, true] {
            let mut s = Scene::new(camera(Projection::Orthographic { half_height: 1.0 }), [0, 0, 0]);
            let near = (Shape::Sphere { center: [0.0, -1.0, 0.33], radius: 0.2 }, [0, 255, 0]);
            let far = (Shape::Sphere { center: [0.0, 1.0, -0.33], radius: 0.5 }, [0, 0, 255]);
            let items = if flip { [far, near] } else { [near, far] };
            for (shape, c) in items {
                s.add(shape, c);
            }
            let f = rasterize(&s, 40, 40);
            let centre = &f.rgb[3 * (20 * 40 + 20)..3 * (20 * 40 + 20) + 3];
            assert!(centre[1] > 0 && centre[2] == 0, "flip {flip}: {centre:?}");
        }
    }

    #[test]
    fn the_floor_behind_the_camera_is_clipped_not_smeared_and_frames_are_deterministic() {
        let mut s = Scene::new(
            Camera {
                eye: [0.0, 0.0, 0.5],
                target: [1.0, 0.0, 0.3],
                up: [0.0, 0.0, 1.0],
                projection: Projection::Perspective { fov_y_deg: 60.0 },
            },
            [10, 20, 30],
        );
        s.add(
            Shape::Checker { center: [0.0, 0.0], z: 0.0, tile: 0.5, tiles_each_way: 20, other: [50, 50, 50] },
            [220, 220, 220],
        );
        s.add(
            Shape::Polyline { points: vec![[1.0, -1.0, 0.01], [1.0, 1.0, 0.01], [-1.0, 1.0, 0.01]], width_px: 3.0 },
            [255, 0, 0],
        );
        let f = rasterize(&s, 80, 60);
        // The sky (top row) is the background, the bottom row is floor.
        assert!(f.rgb[..80 * 3].chunks(3).all(|p| p == [10, 20, 30]));
        assert!(f.rgb[59 * 80 * 3..].chunks(3).all(|p| p != [10, 20, 30]));
        assert_eq!(f, rasterize(&s, 80, 60));
    }

    /// A scan of every pixel, which the row spans must agree with, pixel for pixel.
    fn brute_triangle(c: &mut Canvas, p: [[f64; 3]; 3], color: Rgb) {
        let area = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
        if area.abs() < 1e-12 || !area.is_finite() {
            return;
        }
        for y in 0..c.h {
            for x in 0..c.w {
                c.pixel(&p, area, x, y, color);
            }
        }
    }

    #[test]
    fn the_row_spans_fill_exactly_the_pixels_the_full_scan_fills() {
        let mut rng = crate::rng::Rng::new(3);
        let (w, h) = (61, 47);
        let blank = || Canvas { w, h, rgb: vec![0; w * h * 3], depth: vec![f64::NEG_INFINITY; w * h] };
        let (mut fast, mut slow) = (blank(), blank());
        for k in 0..400u32 {
            // Small, large, thin and off-screen triangles, both windings.
            let s = [2.0, 30.0, 200.0][k as usize % 3];
            let v = |rng: &mut crate::rng::Rng| [rng.range(-20.0, 80.0), rng.range(-20.0, 70.0), rng.range(0.0, 1.0)];
            let a = v(&mut rng);
            let p = [
                a,
                [a[0] + rng.range(-s, s), a[1] + rng.range(-s, s), a[2]],
                [
                    a[0] + rng.range(-s, s),
                    a[1] + rng.range(-1.0, 1.0) * if k % 7 == 0 { 0.01 } else { s },
                    rng.range(0.0, 1.0),
                ],
            ];
            let color = [(k % 251) as u8, (k / 3 % 251) as u8, 7];
            fast.triangle(p, color);
            brute_triangle(&mut slow, p, color);
        }
        assert_eq!(fast.rgb, slow.rgb);
    }

    #[test]
    fn sizes_outside_the_bounds_name_the_field_and_the_bound() {
        assert!(check_size(16, 1920).is_ok());
        let e = check_size(15, 100).unwrap_err().to_string();
        assert!(e.contains("width") && e.contains("[16, 1920]"), "{e}");
        let e = check_size(100, 5000).unwrap_err().to_string();
        assert!(e.contains("height") && e.contains("5000"), "{e}");
    }
}

//! Arrangements of a scene's objects beyond the independent placement of [`crate::scene`]:
//! objects touching a neighbour side by side, objects stacked on another's top face, and
//! objects standing against a wall behind the table. They are what a detector that clusters by
//! density (DBSCAN) merges into one cluster, so sets of them score how well it splits touching
//! objects.
//!
//! | layout | what each scene holds |
//! |---|---|
//! | [`Layout::Random`] | every object placed independently, ≥ `gap_m` apart (the default; scenes as they always were) |
//! | [`Layout::Contact`] | `contact_pairs` pairs of objects side by side, each pair `gap_mm` (0–3 mm) apart at the closest points of their surfaces; the rest as in `random` |
//! | [`Layout::Stack`] | `stacks` objects resting on the top face of another (a box, an upright can or the cup), their base within that face; the rest as in `random` |
//! | [`Layout::Wall`] | a wall at the table's far edge (x = size_x / 2) and `wall_objects` objects whose back is `gap_mm` from it; the rest as in `random` |
//! | [`Layout::Mixed`] | all three in one scene, against a wall at the table's edge |
//!
//! Every gap is measured on the final geometry ([`crate::contact`], GJK) and written to the ground
//! truth; objects not in a relation keep their footprint circles `gap_m` apart, as in `random`.
//! Every object keeps its own label (a stacked object is its own instance). The order of the
//! objects (their labels) is shuffled, so a label says nothing about an object's role.

use exograsp_core::rng::Rng;
use serde::{Deserialize, Serialize};

use crate::catalogue::{ObjectShape, ObjectSpec};
use crate::contact::{offset_at_gap_m, parts_distance_m, parts_extent_m, ConvexPart};
use crate::error::{invalid, SimError};
use crate::geometry::Rot3;
use crate::scene::{PlacedObject, Range, SceneConfig, Table, PLACEMENT_ATTEMPTS};

/// How the objects of a scene are arranged (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// Independent placement, objects apart.
    #[default]
    Random,
    /// Pairs of objects side by side, 0–3 mm apart.
    Contact,
    /// Objects resting on another's top face.
    Stack,
    /// Objects standing against a wall at the table's far edge.
    Wall,
    /// Contact pairs, stacks and wall objects in one scene.
    Mixed,
}

impl Layout {
    /// Every layout, in the order of the documentation.
    pub const ALL: [Layout; 5] = [
        Layout::Random,
        Layout::Contact,
        Layout::Stack,
        Layout::Wall,
        Layout::Mixed,
    ];

    /// Name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Layout::Random => "random",
            Layout::Contact => "contact",
            Layout::Stack => "stack",
            Layout::Wall => "wall",
            Layout::Mixed => "mixed",
        }
    }
}

impl std::fmt::Display for Layout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Layout {
    type Err = SimError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let key = s.trim().to_ascii_lowercase();
        Layout::ALL
            .into_iter()
            .find(|l| l.name() == key)
            .ok_or_else(|| {
                invalid(
                    "layout",
                    "one of random, contact, stack, wall, mixed",
                    format!("{s:?}"),
                )
            })
    }
}

/// The layout of a scene set and its parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LayoutConfig {
    /// Which arrangement.
    pub layout: Layout,
    /// Pairs of objects side by side per scene (`contact`: default 1; `mixed`: default 1).
    pub contact_pairs: usize,
    /// Stacked objects per scene (`stack`: default 1; `mixed`: default 1).
    pub stacks: usize,
    /// Objects against the wall per scene (`wall`: default 2; `mixed`: default 1).
    pub wall_objects: usize,
    /// Gap between the surfaces of a contact pair, and between a wall object and the wall, mm
    /// (drawn uniformly). Default 0–3.
    pub gap_mm: Range,
}

impl Default for LayoutConfig {
    fn default() -> Self {
        Self::of(Layout::Random)
    }
}

/// Largest gap of a contact, mm: beyond it objects are not "touching".
pub const MAX_CONTACT_GAP_MM: f64 = 20.0;

impl LayoutConfig {
    /// The defaults of `layout`.
    pub fn of(layout: Layout) -> Self {
        let (contact_pairs, stacks, wall_objects) = match layout {
            Layout::Random => (0, 0, 0),
            Layout::Contact => (1, 0, 0),
            Layout::Stack => (0, 1, 0),
            Layout::Wall => (0, 0, 2),
            Layout::Mixed => (1, 1, 1),
        };
        Self {
            layout,
            contact_pairs,
            stacks,
            wall_objects,
            gap_mm: Range::new(0.0, 3.0),
        }
    }

    /// Whether this is the independent placement (for `skip_serializing_if`: a default set's
    /// manifest is what it always was).
    pub fn is_random(&self) -> bool {
        self.layout == Layout::Random
    }

    /// Whether the wall stands at the table's far edge (`wall`, `mixed`).
    pub fn wall_at_table_edge(&self) -> bool {
        matches!(self.layout, Layout::Wall | Layout::Mixed)
    }

    /// Objects a scene needs for the arrangements (2 per pair and per stack, 1 per wall object).
    pub fn objects_needed(&self) -> usize {
        2 * self.contact_pairs + 2 * self.stacks + self.wall_objects
    }

    /// Checks the counts against the layout and the gap range; `pool` is the object set (stacks
    /// need objects with a flat top). Errors name the field.
    pub fn validate(&self, pool: &[&'static ObjectSpec]) -> Result<(), SimError> {
        let (contact, stack, wall) = match self.layout {
            Layout::Random => (false, false, false),
            Layout::Contact => (true, false, false),
            Layout::Stack => (false, true, false),
            Layout::Wall => (false, false, true),
            Layout::Mixed => (true, true, true),
        };
        let layout = self.layout;
        if self.contact_pairs > 0 && !contact {
            return Err(invalid(
                "contact_pairs",
                "0 unless the layout is contact or mixed",
                format!("{} with layout {layout}", self.contact_pairs),
            ));
        }
        if self.stacks > 0 && !stack {
            return Err(invalid(
                "stacks",
                "0 unless the layout is stack or mixed",
                format!("{} with layout {layout}", self.stacks),
            ));
        }
        if self.wall_objects > 0 && !wall {
            return Err(invalid(
                "wall_objects",
                "0 unless the layout is wall or mixed",
                format!("{} with layout {layout}", self.wall_objects),
            ));
        }
        let missing = match layout {
            Layout::Random => None,
            Layout::Contact => (self.contact_pairs == 0).then_some("contact_pairs"),
            Layout::Stack => (self.stacks == 0).then_some("stacks"),
            Layout::Wall => (self.wall_objects == 0).then_some("wall_objects"),
            Layout::Mixed => {
                (self.objects_needed() == 0).then_some("contact_pairs/stacks/wall_objects")
            }
        };
        if let Some(field) = missing {
            return Err(invalid(
                field,
                "at least 1 for this layout",
                format!("0 with layout {layout}"),
            ));
        }
        let g = self.gap_mm;
        if !(g.min.is_finite()
            && g.max.is_finite()
            && 0.0 <= g.min
            && g.min <= g.max
            && g.max <= MAX_CONTACT_GAP_MM)
        {
            return Err(invalid(
                "contact_gap_mm",
                "MIN..MAX with 0 <= MIN <= MAX <= 20 mm",
                format!("{}..{}", g.min, g.max),
            ));
        }
        if self.stacks > 0 {
            let lowers = pool.iter().filter(|o| has_flat_top(o)).count();
            if lowers < self.stacks {
                return Err(invalid(
                    "stacks",
                    "at most one stack per object with a flat top (a box, a can or the cup) in \
                     the object set",
                    format!("{} stacks, {lowers} such objects", self.stacks),
                ));
            }
        }
        Ok(())
    }
}

/// Kind of a relation between two objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactKind {
    /// Side by side on the table, `gap` apart.
    Contact,
    /// `objects[1]` rests on the top face of `objects[0]`.
    Stack,
}

impl ContactKind {
    /// Name in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            ContactKind::Contact => "contact",
            ContactKind::Stack => "stack",
        }
    }
}

/// Two objects of a scene in contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ObjectContact {
    /// Side by side or stacked.
    pub kind: ContactKind,
    /// Object indices (a stack: lower, upper).
    pub objects: [usize; 2],
    /// Distance between their surfaces, m, measured on the placed geometry (a stack: the
    /// upper's lowest point above the lower's top, 0).
    pub gap_m: f64,
}

/// An object standing against the wall.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WallContact {
    /// Object index.
    pub object: usize,
    /// Distance from its farthest point to the wall plane, m, measured on the placed geometry.
    pub gap_m: f64,
}

/// Whether `spec` can carry another object on its top face when upright (boxes, cylinders).
pub fn has_flat_top(spec: &ObjectSpec) -> bool {
    matches!(
        spec.shape,
        ObjectShape::Cuboid { .. } | ObjectShape::Cylinder { .. }
    )
}

/// The convex parts of a placed object, world frame.
pub fn object_parts(o: &PlacedObject) -> Vec<ConvexPart> {
    let world_from_object = o.pose();
    o.spec
        .parts(o.lying)
        .into_iter()
        .map(|(shape, object_from_part)| ConvexPart {
            shape,
            pose: world_from_object.compose(&object_from_part),
        })
        .collect()
}

/// A footprint circle: centre (x, y) and radius, m, and the object it belongs to.
#[derive(Debug, Clone, Copy)]
struct Circle {
    object: usize,
    centre: [f64; 2],
    radius_m: f64,
}

/// What [`arrange`] produces.
#[derive(Debug, Clone, PartialEq)]
pub struct Arrangement {
    /// The objects, in label order.
    pub objects: Vec<PlacedObject>,
    /// Contact pairs and stacks.
    pub contacts: Vec<ObjectContact>,
    /// Objects against the wall.
    pub wall_contacts: Vec<WallContact>,
}

struct Builder<'a> {
    table: &'a Table,
    config: &'a SceneConfig,
    objects: Vec<PlacedObject>,
    circles: Vec<Circle>,
}

impl Builder<'_> {
    /// Whether a circle at `c` of radius `r` keeps `gap_m` from every circle but those of
    /// `except`, and lies on the table top.
    fn free(&self, c: [f64; 2], r: f64, except: &[usize]) -> bool {
        let t = self.table;
        let on_table = (c[0] - t.centre_xy_m[0]).abs() <= t.size_xy_m[0] / 2.0 - r
            && (c[1] - t.centre_xy_m[1]).abs() <= t.size_xy_m[1] / 2.0 - r;
        on_table
            && self
                .circles
                .iter()
                .filter(|k| !except.contains(&k.object))
                .all(|k| {
                    (k.centre[0] - c[0]).hypot(k.centre[1] - c[1])
                        >= k.radius_m + r + self.config.gap_m
                })
    }

    fn push(&mut self, o: PlacedObject) -> usize {
        let k = self.objects.len();
        self.circles.push(Circle {
            object: k,
            centre: [o.base_m[0], o.base_m[1]],
            radius_m: o.spec.footprint_radius_m(o.lying),
        });
        self.objects.push(o);
        k
    }

    /// An object on the table, free of the others, within `spread_m` of the table centre (the
    /// independent placement of `scene::place_objects`).
    fn draw_free(
        &self,
        spec: &'static ObjectSpec,
        lying: bool,
        rng: &mut Rng,
    ) -> Option<PlacedObject> {
        let t = self.table;
        let r = spec.footprint_radius_m(lying);
        let half_x = (t.size_xy_m[0] / 2.0 - r - self.config.gap_m).min(self.config.spread_m);
        let half_y = (t.size_xy_m[1] / 2.0 - r - self.config.gap_m).min(self.config.spread_m);
        if half_x <= 0.0 || half_y <= 0.0 {
            return None;
        }
        let x = t.centre_xy_m[0] + half_x * (2.0 * rng.unit_f64() - 1.0);
        let y = t.centre_xy_m[1] + half_y * (2.0 * rng.unit_f64() - 1.0);
        let yaw = std::f64::consts::TAU * rng.unit_f64();
        self.free([x, y], r, &[]).then_some(PlacedObject {
            spec,
            base_m: [x, y, t.height_m],
            yaw_rad: yaw,
            lying,
        })
    }

    fn lying(&self, spec: &ObjectSpec, rng: &mut Rng) -> bool {
        spec.may_lie() && rng.unit_f64() < self.config.lying_probability
    }

    fn placement_error(&self) -> SimError {
        SimError::Placement {
            objects: self.objects.len() + 1,
            table_x_m: self.table.size_xy_m[0],
            table_y_m: self.table.size_xy_m[1],
            attempts: PLACEMENT_ATTEMPTS,
        }
    }

    /// A lower object on the table and an upper one on its top face.
    fn stack(
        &mut self,
        lower: &'static ObjectSpec,
        upper: &'static ObjectSpec,
        rng: &mut Rng,
    ) -> Result<ObjectContact, SimError> {
        let upper_lying = self.lying(upper, rng)
            && upper.footprint_radius_m(true) <= lower.footprint_radius_m(false);
        let r_up = upper.footprint_radius_m(upper_lying);
        for _ in 0..PLACEMENT_ATTEMPTS {
            let Some(lo) = self.draw_free(lower, false, rng) else {
                continue;
            };
            let top_z = lo.base_m[2] + lower.centre_height_m(false) * 2.0;
            for _ in 0..8 {
                // A point of the top face, 10 mm (or 40 % of the smaller half side) inside its
                // edge, in the lower object's frame.
                let local = match lower.shape {
                    ObjectShape::Cuboid {
                        length_mm,
                        width_mm,
                        ..
                    } => {
                        let (hx, hy) = (length_mm / 2000.0, width_mm / 2000.0);
                        let inset = 0.01f64.min(0.4 * hx.min(hy));
                        [
                            (hx - inset) * (2.0 * rng.unit_f64() - 1.0),
                            (hy - inset) * (2.0 * rng.unit_f64() - 1.0),
                        ]
                    }
                    ObjectShape::Cylinder { diameter_mm, .. } => {
                        let r = diameter_mm / 2000.0;
                        let inset = 0.01f64.min(0.4 * r);
                        let rho = (r - inset) * rng.unit_f64().sqrt();
                        let phi = std::f64::consts::TAU * rng.unit_f64();
                        [rho * phi.cos(), rho * phi.sin()]
                    }
                    _ => {
                        return Err(invalid(
                            "stacks",
                            "a lower object with a flat top",
                            lower.name,
                        ))
                    }
                };
                let w = Rot3::about_z(lo.yaw_rad).apply([local[0], local[1], 0.0]);
                let c = [lo.base_m[0] + w[0], lo.base_m[1] + w[1]];
                let yaw = std::f64::consts::TAU * rng.unit_f64();
                // The upper object keeps clear of everything already placed (the lower is not
                // in `circles` yet).
                if self.free(c, r_up, &[]) {
                    let up = PlacedObject {
                        spec: upper,
                        base_m: [c[0], c[1], top_z],
                        yaw_rad: yaw,
                        lying: upper_lying,
                    };
                    let gap_m = -parts_extent_m(&object_parts(&up), [0.0, 0.0, -1.0])
                        - parts_extent_m(&object_parts(&lo), [0.0, 0.0, 1.0]);
                    let a = self.push(lo);
                    let b = self.push(up);
                    return Ok(ObjectContact {
                        kind: ContactKind::Stack,
                        objects: [a, b],
                        gap_m,
                    });
                }
            }
        }
        Err(self.placement_error())
    }

    /// Two objects side by side, `gap` apart.
    fn contact_pair(
        &mut self,
        first: &'static ObjectSpec,
        second: &'static ObjectSpec,
        rng: &mut Rng,
    ) -> Result<ObjectContact, SimError> {
        let first_lying = self.lying(first, rng);
        let second_lying = self.lying(second, rng);
        let r2 = second.footprint_radius_m(second_lying);
        let r1 = first.footprint_radius_m(first_lying);
        let gap = self.config.layout.gap_mm;
        for _ in 0..PLACEMENT_ATTEMPTS {
            let Some(a) = self.draw_free(first, first_lying, rng) else {
                continue;
            };
            let a_parts = object_parts(&a);
            for _ in 0..8 {
                let phi = std::f64::consts::TAU * rng.unit_f64();
                let u = [phi.cos(), phi.sin(), 0.0];
                let yaw = std::f64::consts::TAU * rng.unit_f64();
                let gap_m = gap.sample(rng) / 1000.0;
                let at_a = PlacedObject {
                    spec: second,
                    base_m: a.base_m,
                    yaw_rad: yaw,
                    lying: second_lying,
                };
                let t_far = r1 + r2 + gap_m + 0.05;
                let Some(t) = offset_at_gap_m(&a_parts, &object_parts(&at_a), u, gap_m, t_far)
                else {
                    continue;
                };
                let b = PlacedObject {
                    base_m: [a.base_m[0] + t * u[0], a.base_m[1] + t * u[1], a.base_m[2]],
                    ..at_a
                };
                if self.free([b.base_m[0], b.base_m[1]], r2, &[]) {
                    let measured = parts_distance_m(&a_parts, &object_parts(&b));
                    let i = self.push(a);
                    let j = self.push(b);
                    return Ok(ObjectContact {
                        kind: ContactKind::Contact,
                        objects: [i, j],
                        gap_m: measured,
                    });
                }
            }
        }
        Err(self.placement_error())
    }

    /// An object whose farthest point along +x is `gap` from the wall x = `wall_x_m`.
    fn against_wall(
        &mut self,
        spec: &'static ObjectSpec,
        wall_x_m: f64,
        rng: &mut Rng,
    ) -> Result<WallContact, SimError> {
        let lying = self.lying(spec, rng);
        let r = spec.footprint_radius_m(lying);
        let t = self.table;
        let gap = self.config.layout.gap_mm;
        for _ in 0..PLACEMENT_ATTEMPTS {
            let half_y = (t.size_xy_m[1] / 2.0 - r - self.config.gap_m).min(self.config.spread_m);
            if half_y <= 0.0 {
                break;
            }
            let y = t.centre_xy_m[1] + half_y * (2.0 * rng.unit_f64() - 1.0);
            let yaw = std::f64::consts::TAU * rng.unit_f64();
            let gap_m = gap.sample(rng) / 1000.0;
            let at_origin = PlacedObject {
                spec,
                base_m: [0.0, y, t.height_m],
                yaw_rad: yaw,
                lying,
            };
            let reach = parts_extent_m(&object_parts(&at_origin), [1.0, 0.0, 0.0]);
            let o = PlacedObject {
                base_m: [wall_x_m - gap_m - reach, y, t.height_m],
                ..at_origin
            };
            // The base on the table top (the wall is at or beyond its far edge), clear of the
            // others (the footprint circle may reach past the wall: it bounds, the wall gap is
            // exact).
            let base_on_table = (o.base_m[0] - t.centre_xy_m[0]).abs() <= t.size_xy_m[0] / 2.0;
            let clear = self.circles.iter().all(|k| {
                (k.centre[0] - o.base_m[0]).hypot(k.centre[1] - y)
                    >= k.radius_m + r + self.config.gap_m
            });
            if base_on_table && clear {
                let measured = wall_x_m - parts_extent_m(&object_parts(&o), [1.0, 0.0, 0.0]);
                let k = self.push(o);
                return Ok(WallContact {
                    object: k,
                    gap_m: measured,
                });
            }
        }
        Err(self.placement_error())
    }
}

/// Takes one object passing `keep` from `unused` (uniformly, seeded).
fn take(
    unused: &mut Vec<&'static ObjectSpec>,
    keep: impl Fn(&ObjectSpec) -> bool,
    rng: &mut Rng,
) -> Option<&'static ObjectSpec> {
    let idx: Vec<usize> = (0..unused.len()).filter(|&i| keep(unused[i])).collect();
    if idx.is_empty() {
        return None;
    }
    Some(unused.remove(idx[rng.below(idx.len())]))
}

/// Draws the objects of a scene of a non-random layout: the number of objects (between
/// `min_objects`, raised to what the arrangements need, and `max_objects`), the stacks, contact
/// pairs and wall objects, then the rest placed independently; finally the objects are shuffled
/// (labels carry no role). `wall_x_m` is the wall of `wall` / `mixed`.
pub fn arrange(
    table: &Table,
    wall_x_m: Option<f64>,
    config: &SceneConfig,
    rng: &mut Rng,
) -> Result<Arrangement, SimError> {
    let lc = &config.layout;
    let max = config.max_objects.min(config.pool.len());
    let min = config.min_objects.max(lc.objects_needed());
    if min > max {
        return Err(invalid(
            "max_objects",
            "at least the objects the layout needs (2 per contact pair and per stack, 1 per \
             wall object) and no more than the object set holds",
            format!("{max} (the layout needs {})", lc.objects_needed()),
        ));
    }
    let n = min + rng.below(max - min + 1);
    let mut unused: Vec<&'static ObjectSpec> = config.pool.clone();
    let mut b = Builder {
        table,
        config,
        objects: Vec::with_capacity(n),
        circles: Vec::with_capacity(n),
    };
    let mut contacts = Vec::new();
    let mut wall_contacts = Vec::new();
    for _ in 0..lc.stacks {
        let lower = take(&mut unused, has_flat_top, rng)
            .ok_or_else(|| invalid("stacks", "an object with a flat top per stack", "none left"))?;
        let r = lower.footprint_radius_m(false);
        let upper =
            take(&mut unused, |o| o.footprint_radius_m(false) <= r, rng).ok_or_else(|| {
                invalid(
                    "stacks",
                    "an object no wider than the lower one to put on it",
                    lower.name,
                )
            })?;
        contacts.push(b.stack(lower, upper, rng)?);
    }
    for _ in 0..lc.contact_pairs {
        let first = take(&mut unused, |_| true, rng);
        let second = take(&mut unused, |_| true, rng);
        let (Some(first), Some(second)) = (first, second) else {
            return Err(invalid(
                "contact_pairs",
                "two objects per pair",
                "too few objects",
            ));
        };
        contacts.push(b.contact_pair(first, second, rng)?);
    }
    if lc.wall_objects > 0 {
        let wall = wall_x_m.ok_or_else(|| invalid("wall_objects", "a wall", "none"))?;
        for _ in 0..lc.wall_objects {
            let o = take(&mut unused, |_| true, rng)
                .ok_or_else(|| invalid("wall_objects", "an object per wall object", "none left"))?;
            wall_contacts.push(b.against_wall(o, wall, rng)?);
        }
    }
    while b.objects.len() < n {
        let Some(spec) = take(&mut unused, |_| true, rng) else {
            break;
        };
        let lying = b.lying(spec, rng);
        let placed = (0..PLACEMENT_ATTEMPTS).find_map(|_| b.draw_free(spec, lying, rng));
        match placed {
            Some(o) => {
                b.push(o);
            }
            None => return Err(b.placement_error()),
        }
    }
    // Shuffle (Fisher–Yates); new_index[old] is where object `old` went.
    let count = b.objects.len();
    let mut order: Vec<usize> = (0..count).collect();
    for i in (1..count).rev() {
        let j = rng.below(i + 1);
        order.swap(i, j);
    }
    let mut new_index = vec![0; count];
    for (new, &old) in order.iter().enumerate() {
        new_index[old] = new;
    }
    let objects = order.iter().map(|&old| b.objects[old]).collect();
    for c in &mut contacts {
        c.objects = [new_index[c.objects[0]], new_index[c.objects[1]]];
    }
    for w in &mut wall_contacts {
        w.object = new_index[w.object];
    }
    Ok(Arrangement {
        objects,
        contacts,
        wall_contacts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalogue::parse_object_list;
    use crate::geometry::{sub, Shape, Vec3};
    use crate::scene::{generate_scene, Scene};
    use exograsp_core::rng::Rng;
    use proptest::prelude::*;

    fn config(layout: Layout) -> SceneConfig {
        SceneConfig {
            layout: LayoutConfig::of(layout),
            ..SceneConfig::default()
        }
    }

    fn scene(cfg: &SceneConfig, seed: u64) -> Scene {
        generate_scene(cfg, &mut Rng::new(seed)).unwrap().0
    }

    /// Whether `p` (world) is inside `part`, shrunk by `margin_m` (written from the shapes'
    /// definitions, independently of the support functions and GJK).
    fn inside(part: &ConvexPart, p: Vec3, margin_m: f64) -> bool {
        let q = part
            .pose
            .rotation
            .apply_transpose(sub(p, part.pose.translation_m));
        match part.shape {
            Shape::Sphere { radius_m } => crate::geometry::norm(q) < radius_m - margin_m,
            Shape::Ellipsoid { semi_axes_m: a } => {
                let s = [a[0] - margin_m, a[1] - margin_m, a[2] - margin_m];
                (q[0] / s[0]).powi(2) + (q[1] / s[1]).powi(2) + (q[2] / s[2]).powi(2) < 1.0
            }
            Shape::CappedCylinder {
                radius_m,
                half_height_m,
            } => q[0].hypot(q[1]) < radius_m - margin_m && q[2].abs() < half_height_m - margin_m,
            Shape::Cuboid { half_extents_m: h } => (0..3).all(|k| q[k].abs() < h[k] - margin_m),
        }
    }

    /// Points of a grid (pitch `step_m`) over the bounding box of `parts` that lie inside them.
    fn interior_points(parts: &[ConvexPart], step_m: f64) -> Vec<Vec3> {
        let lo: Vec<f64> = (0..3)
            .map(|k| {
                let mut u = [0.0; 3];
                u[k] = -1.0;
                -parts_extent_m(parts, u)
            })
            .collect();
        let hi: Vec<f64> = (0..3)
            .map(|k| {
                let mut u = [0.0; 3];
                u[k] = 1.0;
                parts_extent_m(parts, u)
            })
            .collect();
        let n = |k: usize| ((hi[k] - lo[k]) / step_m).ceil() as usize + 1;
        let mut out = Vec::new();
        for i in 0..n(0) {
            for j in 0..n(1) {
                for l in 0..n(2) {
                    let p = [
                        lo[0] + i as f64 * step_m,
                        lo[1] + j as f64 * step_m,
                        lo[2] + l as f64 * step_m,
                    ];
                    if parts.iter().any(|q| inside(q, p, 0.0)) {
                        out.push(p);
                    }
                }
            }
        }
        out
    }

    fn overlap_points(a: &PlacedObject, b: &PlacedObject) -> usize {
        let pa = object_parts(a);
        let pb = object_parts(b);
        interior_points(&pb, 0.003)
            .into_iter()
            .filter(|&p| pa.iter().any(|q| inside(q, p, 1e-6)))
            .count()
    }

    #[test]
    fn contact_gaps_lie_in_the_range_on_the_geometry() {
        let mut cfg = config(Layout::Contact);
        cfg.layout.contact_pairs = 2;
        let mut kinds = std::collections::BTreeSet::new();
        for seed in 0..30 {
            let s = scene(&cfg, seed);
            assert_eq!(s.contacts.len(), 2, "seed {seed}");
            for c in &s.contacts {
                assert_eq!(c.kind, ContactKind::Contact);
                let (a, b) = (&s.objects[c.objects[0]], &s.objects[c.objects[1]]);
                let d = parts_distance_m(&object_parts(a), &object_parts(b));
                assert!(
                    (0.0..=0.003 + 1e-7).contains(&d),
                    "seed {seed}: {} and {} {d} m apart",
                    a.spec.name,
                    b.spec.name
                );
                assert!((d - c.gap_m).abs() < 1e-9);
                // Side by side on the table.
                assert_eq!(a.base_m[2], s.table.height_m);
                assert_eq!(b.base_m[2], s.table.height_m);
                // No point of one is inside the other (a 3 mm grid).
                assert_eq!(overlap_points(a, b), 0, "seed {seed}");
                kinds.insert(a.spec.name);
                kinds.insert(b.spec.name);
            }
        }
        // Various objects take part, boxes and cylinders among them.
        assert!(kinds.len() >= 10, "{kinds:?}");
        assert!(kinds.contains("small_storage_box") || kinds.contains("chewing_gum_box"));
    }

    #[test]
    fn stacked_objects_rest_on_the_lower_top_face() {
        let mut cfg = config(Layout::Stack);
        cfg.layout.stacks = 2;
        for seed in 0..30 {
            let s = scene(&cfg, seed);
            assert_eq!(s.contacts.len(), 2);
            for c in &s.contacts {
                assert_eq!(c.kind, ContactKind::Stack);
                let (lo, up) = (&s.objects[c.objects[0]], &s.objects[c.objects[1]]);
                assert!(has_flat_top(lo.spec) && !lo.lying);
                assert_eq!(lo.base_m[2], s.table.height_m);
                // The upper one's base is at the lower one's top ...
                let top = parts_extent_m(&object_parts(lo), [0.0, 0.0, 1.0]);
                assert!((up.base_m[2] - top).abs() < 1e-12, "seed {seed}");
                let bottom = -parts_extent_m(&object_parts(up), [0.0, 0.0, -1.0]);
                assert!((bottom - top).abs() < 1e-12);
                assert!(c.gap_m.abs() < 1e-12);
                // ... within its top face.
                let q = Rot3::about_z(lo.yaw_rad).apply_transpose(sub(up.base_m, lo.base_m));
                match lo.spec.shape {
                    ObjectShape::Cuboid {
                        length_mm,
                        width_mm,
                        ..
                    } => assert!(
                        q[0].abs() < length_mm / 2000.0 && q[1].abs() < width_mm / 2000.0,
                        "{q:?}"
                    ),
                    ObjectShape::Cylinder { diameter_mm, .. } => {
                        assert!(q[0].hypot(q[1]) < diameter_mm / 2000.0)
                    }
                    _ => unreachable!(),
                }
                assert!(up.spec.footprint_radius_m(up.lying) <= lo.spec.footprint_radius_m(false));
                assert_eq!(overlap_points(lo, up), 0, "seed {seed}");
            }
        }
    }

    #[test]
    fn wall_objects_stand_at_the_wall() {
        let cfg = config(Layout::Wall);
        for seed in 0..30 {
            let (s, pose) = generate_scene(&cfg, &mut Rng::new(seed)).unwrap();
            let wall = s.wall_x_m.unwrap();
            assert_eq!(wall, s.table.size_xy_m[0] / 2.0);
            assert_eq!(s.wall_contacts.len(), 2);
            for w in &s.wall_contacts {
                let o = &s.objects[w.object];
                let reach = parts_extent_m(&object_parts(o), [1.0, 0.0, 0.0]);
                let gap = wall - reach;
                assert!((0.0..=0.003 + 1e-12).contains(&gap), "seed {seed}: {gap}");
                assert!((gap - w.gap_m).abs() < 1e-12);
                assert!(o.base_m[0] <= wall);
            }
            for o in &s.objects {
                assert!(parts_extent_m(&object_parts(o), [1.0, 0.0, 0.0]) <= wall + 1e-12);
            }
            assert!(pose.translation_m[0] < wall - crate::scene::CAMERA_WALL_CLEARANCE_M);
        }
    }

    #[test]
    fn the_random_layouts_wall_is_always_in_front_of_the_camera() {
        // `--wall` without a layout: the wall stands 0.2–0.6 m beyond the table's far edge and
        // the camera circles the objects; from behind the one-sided wall it would see through
        // (seed 220 drew such a pose).
        let cfg = SceneConfig {
            wall: true,
            ..SceneConfig::default()
        };
        for seed in 0..2000 {
            let (s, pose) = generate_scene(&cfg, &mut Rng::new(seed)).unwrap();
            let wall = s.wall_x_m.unwrap();
            assert!(
                pose.translation_m[0] < wall - crate::scene::CAMERA_WALL_CLEARANCE_M,
                "seed {seed}: camera x {} behind the wall at {wall}",
                pose.translation_m[0]
            );
        }
    }

    #[test]
    fn layouts_are_deterministic_and_seeded() {
        for layout in [Layout::Contact, Layout::Stack, Layout::Wall, Layout::Mixed] {
            let cfg = config(layout);
            let a = generate_scene(&cfg, &mut Rng::new(5)).unwrap();
            let b = generate_scene(&cfg, &mut Rng::new(5)).unwrap();
            assert_eq!(a, b, "{layout}");
            let c = generate_scene(&cfg, &mut Rng::new(6)).unwrap();
            assert_ne!(a.0, c.0, "{layout}");
        }
    }

    #[test]
    fn mixed_holds_every_arrangement_and_labels_are_shuffled() {
        let cfg = config(Layout::Mixed);
        let mut first_index = std::collections::BTreeSet::new();
        for seed in 0..20 {
            let s = scene(&cfg, seed);
            assert!(s.objects.len() >= 5 && s.objects.len() <= 6);
            let kinds: Vec<ContactKind> = s.contacts.iter().map(|c| c.kind).collect();
            assert!(kinds.contains(&ContactKind::Contact) && kinds.contains(&ContactKind::Stack));
            assert_eq!(s.wall_contacts.len(), 1);
            first_index.insert(s.contacts[0].objects[0]);
            // Each object is in at most one relation.
            let mut seen = std::collections::BTreeSet::new();
            for k in s
                .contacts
                .iter()
                .flat_map(|c| c.objects)
                .chain(s.wall_contacts.iter().map(|w| w.object))
            {
                assert!(seen.insert(k), "seed {seed}: object {k} twice");
            }
        }
        assert!(first_index.len() > 2, "{first_index:?}");
    }

    #[test]
    fn bad_layouts_are_named() {
        let err = |cfg: &SceneConfig| cfg.validate().unwrap_err().to_string();
        let mut c = config(Layout::Contact);
        c.layout.stacks = 1;
        assert!(err(&c).contains("invalid stacks: expected 0 unless the layout is stack or mixed, got 1 with layout contact"), "{}", err(&c));
        let mut c = config(Layout::Contact);
        c.layout.contact_pairs = 0;
        assert!(
            err(&c).contains("invalid contact_pairs: expected at least 1"),
            "{}",
            err(&c)
        );
        let mut c = config(Layout::Mixed);
        c.max_objects = 4;
        assert!(err(&c).contains("invalid max_objects"), "{}", err(&c));
        let mut c = config(Layout::Wall);
        c.layout.gap_mm = Range::new(3.0, 1.0);
        assert!(err(&c).contains("invalid contact_gap_mm"), "{}", err(&c));
        let mut c = config(Layout::Stack);
        c.pool = parse_object_list("apple,banana,plum").unwrap();
        assert!(err(&c).contains("invalid stacks"), "{}", err(&c));
        let mut c = config(Layout::Random);
        c.layout.wall_objects = 1;
        assert!(err(&c).contains("invalid wall_objects"), "{}", err(&c));
        let e = "stacked".parse::<Layout>().unwrap_err().to_string();
        assert!(e.contains("random, contact, stack, wall, mixed"), "{e}");
        assert_eq!(" Mixed ".parse::<Layout>().unwrap(), Layout::Mixed);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// No two objects overlap: objects in no relation keep at least `gap_m` between their
        /// surfaces, contact pairs keep their 0–3 mm, a stacked object lies above its lower
        /// one's top, and nothing reaches past the wall.
        #[test]
        fn no_two_objects_overlap(seed in any::<u64>(), which in 0usize..4, extra in 0usize..2) {
            let layout = [Layout::Contact, Layout::Stack, Layout::Wall, Layout::Mixed][which];
            let mut cfg = config(layout);
            match layout {
                Layout::Contact => cfg.layout.contact_pairs += extra,
                Layout::Stack => cfg.layout.stacks += extra,
                _ => {}
            }
            let s = scene(&cfg, seed);
            let parts: Vec<Vec<ConvexPart>> = s.objects.iter().map(object_parts).collect();
            for i in 0..s.objects.len() {
                for j in i + 1..s.objects.len() {
                    let rel = s.contacts.iter().find(|c| {
                        c.objects == [i, j] || c.objects == [j, i]
                    });
                    let d = parts_distance_m(&parts[i], &parts[j]);
                    match rel.map(|c| c.kind) {
                        None => prop_assert!(d >= cfg.gap_m - 1e-9, "{} {}: {}", i, j, d),
                        Some(ContactKind::Contact) => {
                            prop_assert!((0.0..=0.003 + 1e-7).contains(&d), "{}", d)
                        }
                        Some(ContactKind::Stack) => {
                            let c = rel.unwrap();
                            let (lo, up) = (&parts[c.objects[0]], &parts[c.objects[1]]);
                            let top = parts_extent_m(lo, [0.0, 0.0, 1.0]);
                            let bottom = -parts_extent_m(up, [0.0, 0.0, -1.0]);
                            prop_assert!(bottom >= top - 1e-12);
                        }
                    }
                }
                if let Some(w) = s.wall_x_m {
                    if cfg.layout.wall_at_table_edge() {
                        prop_assert!(parts_extent_m(&parts[i], [1.0, 0.0, 0.0]) <= w + 1e-12);
                    }
                }
            }
        }
    }
}

//! Seeded tabletop scenes: a finite table on the floor, an optional wall, objects of the
//! catalogue standing on the table without overlap, and a wrist-camera pose looking down at them.

use exograsp_core::rng::Rng;
use serde::Serialize;

use crate::catalogue::{ObjectSpec, CATALOGUE};
use crate::error::{invalid, SimError};
use crate::geometry::{add, InfinitePlane, Pose, Rot3, Shape, Solid, Vec3};
use crate::layout::{arrange, LayoutConfig, ObjectContact, WallContact};

/// Label of a pixel that sees nothing or has no depth.
pub const LABEL_NONE: u16 = 0;
/// Label of the table (top, edges and legs).
pub const LABEL_TABLE: u16 = 1;
/// Label of the floor, the wall and anything else in the background.
pub const LABEL_BACKGROUND: u16 = 2;
/// Label of object 0; object k is `LABEL_OBJECT0 + k`.
pub const LABEL_OBJECT0: u16 = 10;

/// The table: a slab whose top is the rectangle |x − cx| ≤ sx/2, |y − cy| ≤ sy/2 at z = height,
/// on four legs standing on the floor (z = 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Table {
    /// Centre of the top, (x, y), m.
    pub centre_xy_m: [f64; 2],
    /// Size of the top along x and y, m.
    pub size_xy_m: [f64; 2],
    /// Height of the top above the floor, m.
    pub height_m: f64,
    /// Thickness of the top slab, m.
    pub thickness_m: f64,
}

/// An object of the catalogue resting on the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlacedObject {
    /// Which object.
    pub spec: &'static ObjectSpec,
    /// Contact point on the table top, world frame, m.
    pub base_m: Vec3,
    /// Rotation about the vertical, rad.
    pub yaw_rad: f64,
    /// Lying on its side (cylinders that may lie only).
    pub lying: bool,
}

impl PlacedObject {
    /// `world_from_object`: the resting frame (origin at the contact point, z up) in the world.
    pub fn pose(&self) -> Pose {
        Pose {
            rotation: Rot3::about_z(self.yaw_rad),
            translation_m: self.base_m,
        }
    }
    /// Geometric centre (bounding-box centre) in the world frame, m.
    pub fn centre_m(&self) -> Vec3 {
        add(
            self.base_m,
            [0.0, 0.0, self.spec.centre_height_m(self.lying)],
        )
    }
}

/// A complete static scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scene {
    /// The table.
    pub table: Table,
    /// x of the wall plane (the wall is the plane x = wall_x, facing −x), if any, m.
    pub wall_x_m: Option<f64>,
    /// The objects; object k gets label `LABEL_OBJECT0 + k`.
    pub objects: Vec<PlacedObject>,
    /// Pairs of objects side by side or stacked ([`crate::layout`]; empty for `random`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub contacts: Vec<ObjectContact>,
    /// Objects standing against the wall ([`crate::layout`]; empty for `random`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub wall_contacts: Vec<WallContact>,
}

impl Scene {
    /// All bounded solids of the scene (table top, legs, object parts), world frame.
    pub fn solids(&self) -> Vec<Solid> {
        let t = &self.table;
        let mut out = Vec::with_capacity(5 + 2 * self.objects.len());
        out.push(Solid {
            shape: Shape::Cuboid {
                half_extents_m: [
                    t.size_xy_m[0] / 2.0,
                    t.size_xy_m[1] / 2.0,
                    t.thickness_m / 2.0,
                ],
            },
            pose: Pose {
                rotation: Rot3::IDENTITY,
                translation_m: [
                    t.centre_xy_m[0],
                    t.centre_xy_m[1],
                    t.height_m - t.thickness_m / 2.0,
                ],
            },
            label: LABEL_TABLE,
        });
        let leg_half = 0.025;
        let leg_h = (t.height_m - t.thickness_m) / 2.0;
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                out.push(Solid {
                    shape: Shape::Cuboid {
                        half_extents_m: [leg_half, leg_half, leg_h],
                    },
                    pose: Pose {
                        rotation: Rot3::IDENTITY,
                        translation_m: [
                            t.centre_xy_m[0] + sx * (t.size_xy_m[0] / 2.0 - 0.05),
                            t.centre_xy_m[1] + sy * (t.size_xy_m[1] / 2.0 - 0.05),
                            leg_h,
                        ],
                    },
                    label: LABEL_TABLE,
                });
            }
        }
        for (k, o) in self.objects.iter().enumerate() {
            let world_from_object = o.pose();
            for (shape, object_from_part) in o.spec.parts(o.lying) {
                out.push(Solid {
                    shape,
                    pose: world_from_object.compose(&object_from_part),
                    label: object_label(k),
                });
            }
        }
        out
    }

    /// The unbounded planes: the floor (z = 0) and the wall if present.
    pub fn planes(&self) -> Vec<InfinitePlane> {
        let mut out = vec![InfinitePlane {
            normal: [0.0, 0.0, 1.0],
            offset_m: 0.0,
            label: LABEL_BACKGROUND,
        }];
        if let Some(x) = self.wall_x_m {
            out.push(InfinitePlane {
                normal: [-1.0, 0.0, 0.0],
                offset_m: -x,
                label: LABEL_BACKGROUND,
            });
        }
        out
    }
}

/// Label of object `k`.
pub fn object_label(k: usize) -> u16 {
    LABEL_OBJECT0.saturating_add(u16::try_from(k).unwrap_or(u16::MAX))
}

/// A closed range [min, max] to draw uniformly from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Range {
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
}

impl Range {
    /// [min, max].
    pub const fn new(min: f64, max: f64) -> Self {
        Self { min, max }
    }
    /// A uniform draw.
    pub fn sample(&self, rng: &mut Rng) -> f64 {
        self.min + (self.max - self.min) * rng.unit_f64()
    }
    fn check(
        &self,
        field: &'static str,
        expected: &'static str,
        lo: f64,
        hi: f64,
    ) -> Result<(), SimError> {
        if !(self.min.is_finite()
            && self.max.is_finite()
            && self.min <= self.max
            && self.min >= lo
            && self.max <= hi)
        {
            return Err(invalid(
                field,
                expected,
                format!("{}..{}", self.min, self.max),
            ));
        }
        Ok(())
    }
}

/// Wrist-camera pose distribution for single scenes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CameraConfig {
    /// Distance from the camera to the point it looks at on the table, m. Default 0.3–0.9.
    pub distance_m: Range,
    /// Pitch of the optical axis below the horizontal, degrees. Default 30–70.
    pub pitch_deg: Range,
    /// Roll about the optical axis, degrees (uniform in ±roll). Default 10.
    pub roll_deg: f64,
    /// The look-at point is an object's contact point plus a uniform offset of up to this in x
    /// and y, m. Default 0.05.
    pub look_jitter_m: f64,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            distance_m: Range::new(0.3, 0.9),
            pitch_deg: Range::new(30.0, 70.0),
            roll_deg: 10.0,
            look_jitter_m: 0.05,
        }
    }
}

/// How scenes are drawn.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneConfig {
    /// Objects to draw from (each appears at most once per scene). Default: all 15.
    pub pool: Vec<&'static ObjectSpec>,
    /// Fewest objects per scene. Default 2.
    pub min_objects: usize,
    /// Most objects per scene (clamped to the pool size). Default 6.
    pub max_objects: usize,
    /// Table top size along x, m. Default 0.9–1.6.
    pub table_x_m: Range,
    /// Table top size along y, m. Default 0.6–1.0.
    pub table_y_m: Range,
    /// Table height, m. Default 0.70–0.78.
    pub table_height_m: Range,
    /// Add a wall behind the table (at +x, 0.2–0.6 m beyond its far edge). Default off. The
    /// `wall` and `mixed` layouts put theirs at the table's far edge instead.
    pub wall: bool,
    /// Objects are kept this far from each other (footprint circles) and from the table edge, m.
    /// Default 0.02.
    pub gap_m: f64,
    /// Probability that a can that may lie is placed lying. Default 0.25.
    pub lying_probability: f64,
    /// The objects are placed within this distance of the table centre (in x and y), m, so that
    /// they cluster in view as on the paper's table. Default 0.35.
    pub spread_m: f64,
    /// Camera pose distribution.
    pub camera: CameraConfig,
    /// How the objects are arranged ([`crate::layout`]) in single scenes ([`generate_scene`];
    /// approach sequences place their objects independently whatever this says). Default
    /// `random`: independent placement (not written to manifests, which stay as they were).
    #[serde(skip_serializing_if = "LayoutConfig::is_random")]
    pub layout: LayoutConfig,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            pool: CATALOGUE.iter().collect(),
            min_objects: 2,
            max_objects: 6,
            table_x_m: Range::new(0.9, 1.6),
            table_y_m: Range::new(0.6, 1.0),
            table_height_m: Range::new(0.70, 0.78),
            wall: false,
            gap_m: 0.02,
            lying_probability: 0.25,
            spread_m: 0.35,
            camera: CameraConfig::default(),
            layout: LayoutConfig::default(),
        }
    }
}

/// Attempts per object before placement gives up.
pub const PLACEMENT_ATTEMPTS: usize = 500;

impl SceneConfig {
    /// Checks every field; errors name the field and the expected range.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.pool.is_empty() {
            return Err(invalid("objects", "at least one object", "an empty set"));
        }
        if self.min_objects == 0 || self.min_objects > self.max_objects {
            return Err(invalid(
                "min_objects/max_objects",
                "1 <= min_objects <= max_objects",
                format!("{}/{}", self.min_objects, self.max_objects),
            ));
        }
        if self.min_objects > self.pool.len() {
            return Err(invalid(
                "min_objects",
                "at most the number of objects in the set",
                format!("{} (set has {})", self.min_objects, self.pool.len()),
            ));
        }
        self.table_x_m.check("table_x_m", "0.3..5 m", 0.3, 5.0)?;
        self.table_y_m.check("table_y_m", "0.3..5 m", 0.3, 5.0)?;
        self.table_height_m
            .check("table_height_m", "0.2..1.5 m", 0.2, 1.5)?;
        if !(self.gap_m.is_finite() && (0.0..=0.5).contains(&self.gap_m)) {
            return Err(invalid("gap_m", "0..0.5 m", self.gap_m));
        }
        if !(0.0..=1.0).contains(&self.lying_probability) {
            return Err(invalid("lying_probability", "0..1", self.lying_probability));
        }
        if !(self.spread_m.is_finite() && self.spread_m > 0.0) {
            return Err(invalid("spread_m", "a value > 0 m", self.spread_m));
        }
        let c = &self.camera;
        c.distance_m
            .check("camera.distance_m", "0.1..5 m", 0.1, 5.0)?;
        c.pitch_deg
            .check("camera.pitch_deg", "5..89 degrees", 5.0, 89.0)?;
        if !(c.roll_deg.is_finite() && (0.0..=90.0).contains(&c.roll_deg)) {
            return Err(invalid("camera.roll_deg", "0..90 degrees", c.roll_deg));
        }
        if !(c.look_jitter_m.is_finite() && c.look_jitter_m >= 0.0) {
            return Err(invalid(
                "camera.look_jitter_m",
                "a value >= 0 m",
                c.look_jitter_m,
            ));
        }
        self.layout.validate(&self.pool)?;
        let needed = self.layout.objects_needed();
        if needed > self.max_objects.min(self.pool.len()) {
            return Err(invalid(
                "max_objects",
                "at least the objects the layout needs (2 per contact pair and per stack, 1 per \
                 wall object), from an object set that holds as many",
                format!(
                    "{} with {} objects in the set (the layout needs {needed})",
                    self.max_objects,
                    self.pool.len()
                ),
            ));
        }
        Ok(())
    }
}

/// Draws the table and wall.
fn draw_table(config: &SceneConfig, rng: &mut Rng) -> (Table, Option<f64>) {
    let table = Table {
        centre_xy_m: [0.0, 0.0],
        size_xy_m: [config.table_x_m.sample(rng), config.table_y_m.sample(rng)],
        height_m: config.table_height_m.sample(rng),
        thickness_m: 0.03,
    };
    let wall = if config.layout.wall_at_table_edge() {
        Some(table.centre_xy_m[0] + table.size_xy_m[0] / 2.0)
    } else {
        config
            .wall
            .then(|| table.size_xy_m[0] / 2.0 + 0.2 + 0.4 * rng.unit_f64())
    };
    (table, wall)
}

/// Places `objects` on the table without overlap (rejection sampling).
pub fn place_objects(
    table: &Table,
    objects: &[&'static ObjectSpec],
    config: &SceneConfig,
    rng: &mut Rng,
) -> Result<Vec<PlacedObject>, SimError> {
    let mut placed: Vec<(PlacedObject, f64)> = Vec::with_capacity(objects.len());
    for spec in objects {
        let lying = spec.may_lie() && rng.unit_f64() < config.lying_probability;
        let r = spec.footprint_radius_m(lying);
        let mut ok = None;
        for _ in 0..PLACEMENT_ATTEMPTS {
            let half_x = (table.size_xy_m[0] / 2.0 - r - config.gap_m).min(config.spread_m);
            let half_y = (table.size_xy_m[1] / 2.0 - r - config.gap_m).min(config.spread_m);
            if half_x <= 0.0 || half_y <= 0.0 {
                break;
            }
            let x = table.centre_xy_m[0] + half_x * (2.0 * rng.unit_f64() - 1.0);
            let y = table.centre_xy_m[1] + half_y * (2.0 * rng.unit_f64() - 1.0);
            let yaw = std::f64::consts::TAU * rng.unit_f64();
            let free = placed.iter().all(|(p, pr)| {
                let dx = p.base_m[0] - x;
                let dy = p.base_m[1] - y;
                dx.hypot(dy) >= pr + r + config.gap_m
            });
            if free {
                ok = Some(PlacedObject {
                    spec,
                    base_m: [x, y, table.height_m],
                    yaw_rad: yaw,
                    lying,
                });
                break;
            }
        }
        match ok {
            Some(p) => placed.push((p, r)),
            None => {
                return Err(SimError::Placement {
                    objects: objects.len(),
                    table_x_m: table.size_xy_m[0],
                    table_y_m: table.size_xy_m[1],
                    attempts: PLACEMENT_ATTEMPTS,
                })
            }
        }
    }
    Ok(placed.into_iter().map(|(p, _)| p).collect())
}

/// Picks `n` distinct objects from the pool (partial Fisher–Yates).
fn pick_objects(pool: &[&'static ObjectSpec], n: usize, rng: &mut Rng) -> Vec<&'static ObjectSpec> {
    let mut idx: Vec<usize> = (0..pool.len()).collect();
    let n = n.min(pool.len());
    for i in 0..n {
        let j = i + rng.below(idx.len() - i);
        idx.swap(i, j);
    }
    idx[..n].iter().map(|&i| pool[i]).collect()
}

/// A camera at `distance_m` from `look_at_m`, looking at it from azimuth `azimuth_rad` (the
/// direction the camera looks along, projected on the floor) and `pitch_rad` below horizontal.
pub fn camera_pose_looking_at(
    look_at_m: Vec3,
    distance_m: f64,
    azimuth_rad: f64,
    pitch_rad: f64,
    roll_rad: f64,
) -> Option<Pose> {
    let (sp, cp) = pitch_rad.sin_cos();
    let (sa, ca) = azimuth_rad.sin_cos();
    let forward = [cp * ca, cp * sa, -sp];
    let eye = add(
        look_at_m,
        [
            -distance_m * forward[0],
            -distance_m * forward[1],
            -distance_m * forward[2],
        ],
    );
    Pose::look_at(eye, look_at_m, roll_rad)
}

/// Whether the point `p_m` is inside (or within `margin_m` of) a solid's bounding sphere.
pub fn inside_any(solids: &[Solid], p_m: Vec3, margin_m: f64) -> bool {
    solids.iter().any(|s| {
        let c = s.pose.translation_m;
        let d = crate::geometry::norm(crate::geometry::sub(p_m, c));
        d < s.shape.bounding_radius_m() + margin_m
    })
}

/// Draws one scene and a `world_from_camera` pose from `rng`.
pub fn generate_scene(config: &SceneConfig, rng: &mut Rng) -> Result<(Scene, Pose), SimError> {
    config.validate()?;
    let (table, wall_x_m) = draw_table(config, rng);
    if !config.layout.is_random() {
        let a = arrange(&table, wall_x_m, config, rng)?;
        let scene = Scene {
            table,
            wall_x_m,
            objects: a.objects,
            contacts: a.contacts,
            wall_contacts: a.wall_contacts,
        };
        let pose = draw_camera_in_front(&scene, &config.camera, true, rng)?;
        return Ok((scene, pose));
    }
    let max = config.max_objects.min(config.pool.len());
    let n = config.min_objects + rng.below(max - config.min_objects + 1);
    let chosen = pick_objects(&config.pool, n, rng);
    let objects = place_objects(&table, &chosen, config, rng)?;
    let scene = Scene {
        table,
        wall_x_m,
        objects,
        contacts: Vec::new(),
        wall_contacts: Vec::new(),
    };
    let pose = draw_camera(&scene, &config.camera, rng)?;
    Ok((scene, pose))
}

/// Draws a camera pose looking at a random object of the scene (or the table centre), in front
/// of the wall if the scene has one.
pub fn draw_camera(scene: &Scene, camera: &CameraConfig, rng: &mut Rng) -> Result<Pose, SimError> {
    draw_camera_in_front(scene, camera, scene.wall_x_m.is_some(), rng)
}

/// Least distance of the camera in front of the wall (`in_front_of_wall`), m.
pub const CAMERA_WALL_CLEARANCE_M: f64 = 0.05;

/// [`draw_camera`]; with `in_front_of_wall` (every scene with a wall), poses whose centre is not
/// at least [`CAMERA_WALL_CLEARANCE_M`] in front of the wall are drawn again (the wall is
/// one-sided: from behind it the camera would see through it).
fn draw_camera_in_front(
    scene: &Scene,
    camera: &CameraConfig,
    in_front_of_wall: bool,
    rng: &mut Rng,
) -> Result<Pose, SimError> {
    let solids = scene.solids();
    for _ in 0..PLACEMENT_ATTEMPTS {
        let base = if scene.objects.is_empty() {
            [
                scene.table.centre_xy_m[0],
                scene.table.centre_xy_m[1],
                scene.table.height_m,
            ]
        } else {
            scene.objects[rng.below(scene.objects.len())].base_m
        };
        let j = camera.look_jitter_m;
        let look = [
            base[0] + j * (2.0 * rng.unit_f64() - 1.0),
            base[1] + j * (2.0 * rng.unit_f64() - 1.0),
            scene.table.height_m,
        ];
        let d = camera.distance_m.sample(rng);
        let pitch = camera.pitch_deg.sample(rng).to_radians();
        let azimuth = std::f64::consts::TAU * rng.unit_f64();
        let roll = camera.roll_deg.to_radians() * (2.0 * rng.unit_f64() - 1.0);
        if let Some(pose) = camera_pose_looking_at(look, d, azimuth, pitch, roll) {
            // The camera must not sit inside an object (the table's bounding sphere is huge, so
            // only object parts are checked).
            let objects: Vec<Solid> = solids
                .iter()
                .copied()
                .filter(|s| s.label >= LABEL_OBJECT0)
                .collect();
            let behind_wall = in_front_of_wall
                && scene
                    .wall_x_m
                    .is_some_and(|x| pose.translation_m[0] > x - CAMERA_WALL_CLEARANCE_M);
            if !behind_wall && !inside_any(&objects, pose.translation_m, 0.05) {
                return Ok(pose);
            }
        }
    }
    Err(invalid(
        "camera",
        "a pose outside every object",
        "none found: the objects fill the camera distance range",
    ))
}

//! The paper's 15 objects (Section II-A) at their real sizes, as analytic shapes, with grasp type
//! and seen/unseen category.
//!
//! Sizes of the seven YCB objects are the dimensions published for the YCB set (Calli et al.,
//! "The YCB object and model set", IEEE RAM 2015, table of food and shape items: banana 36 × 190,
//! strawberry 43.8 × 55, apple 75, pear 66.2 × 100, orange 94, plum 52, softball 96, all mm). The
//! eight unseen objects are everyday items the paper does not dimension; their sizes are typical
//! retail sizes (stated per object in [`ObjectSpec::size_source`]) and should be replaced by the
//! lab's measurements when available. Grasp types follow the paper's three classes (pinch,
//! spherical, cylindrical; Fig. 2); the per-object assignment is not listed in the paper's text, so
//! it is our reading of the objects' shapes and sizes.

use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::geometry::{Pose, Rot3, Shape, Vec3};

/// Spheres of the pear's shape ([`ObjectShape::Pear`]), the lower and the upper included.
pub const PEAR_SPHERES: usize = 5;
const _: () = assert!(
    PEAR_SPHERES >= 2,
    "the pear needs its lower and its upper sphere"
);

/// Grasp class of the paper (Section II-A, after Calli et al.).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspType {
    /// Thumb against one or two fingertips.
    Pinch,
    /// Whole hand around a round object.
    Spherical,
    /// Whole hand around a long or cylindrical object.
    Cylindrical,
}

/// Whether the paper counts the object as part of the YCB ("seen") set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    /// One of the 7 YCB objects.
    Seen,
    /// One of the 8 additional everyday objects.
    Unseen,
}

/// Geometry of a catalogue object, in mm, in its resting pose on the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ObjectShape {
    /// A sphere resting on the table.
    Sphere {
        /// Diameter, mm.
        diameter_mm: f64,
    },
    /// An ellipsoid lying with its long axis horizontal.
    Ellipsoid {
        /// Long horizontal axis, mm.
        length_mm: f64,
        /// Short horizontal axis, mm.
        width_mm: f64,
        /// Vertical axis, mm.
        height_mm: f64,
    },
    /// A pear: a lower sphere of the full diameter tapering to an upper sphere of the neck
    /// diameter through [`PEAR_SPHERES`] spheres in all, their centres evenly spaced on the axis
    /// and their radii linear between the two. Adjacent spheres meet at a fold of about 30° at most,
    /// the gentle waist of a real pear; two spheres alone meet at a 122° valley, which makes
    /// any convexity-based segmentation (LCCP's, this project's separation stage) see two
    /// stacked balls — no real pear has that crease.
    Pear {
        /// Largest diameter (of the lower sphere), mm.
        diameter_mm: f64,
        /// Total height, mm.
        height_mm: f64,
        /// Diameter of the upper sphere, mm.
        neck_diameter_mm: f64,
    },
    /// A capped cylinder standing upright, or lying when `may_lie` and the scene says so.
    Cylinder {
        /// Diameter, mm.
        diameter_mm: f64,
        /// Height, mm.
        height_mm: f64,
        /// Whether the object may also rest lying on its side (cans, not cups).
        may_lie: bool,
    },
    /// A box lying on its largest face (or standing, if `height_mm` is given so), yawed.
    Cuboid {
        /// Long horizontal side, mm.
        length_mm: f64,
        /// Short horizontal side, mm.
        width_mm: f64,
        /// Vertical side, mm.
        height_mm: f64,
    },
}

/// One of the paper's 15 objects.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ObjectSpec {
    /// Identifier used on the command line and in ground-truth files (snake_case).
    pub name: &'static str,
    /// Seen (YCB) or unseen.
    pub category: Category,
    /// Grasp type.
    pub grasp: GraspType,
    /// Shape and size.
    pub shape: ObjectShape,
    /// Where the size comes from.
    pub size_source: &'static str,
}

/// The catalogue: the 7 seen (YCB) objects, then the 8 unseen ones, in the paper's order.
pub const CATALOGUE: [ObjectSpec; 15] = [
    ObjectSpec {
        name: "banana",
        category: Category::Seen,
        grasp: GraspType::Cylindrical,
        shape: ObjectShape::Ellipsoid {
            length_mm: 190.0,
            width_mm: 36.0,
            height_mm: 36.0,
        },
        size_source: "YCB 011_banana, 36 x 190 mm (straight ellipsoid; the real banana is curved)",
    },
    ObjectSpec {
        name: "strawberry",
        category: Category::Seen,
        grasp: GraspType::Pinch,
        shape: ObjectShape::Ellipsoid {
            length_mm: 55.0,
            width_mm: 43.8,
            height_mm: 43.8,
        },
        size_source: "YCB 012_strawberry, 43.8 x 55 mm, lying on its side",
    },
    ObjectSpec {
        name: "softball",
        category: Category::Seen,
        grasp: GraspType::Spherical,
        shape: ObjectShape::Sphere { diameter_mm: 96.0 },
        size_source: "YCB 054_softball, 96 mm",
    },
    ObjectSpec {
        name: "apple",
        category: Category::Seen,
        grasp: GraspType::Spherical,
        shape: ObjectShape::Sphere { diameter_mm: 75.0 },
        size_source: "YCB 013_apple, 75 mm",
    },
    ObjectSpec {
        name: "pear",
        category: Category::Seen,
        grasp: GraspType::Spherical,
        shape: ObjectShape::Pear {
            diameter_mm: 66.2,
            height_mm: 100.0,
            neck_diameter_mm: 40.0,
        },
        size_source: "YCB 016_pear, 66.2 x 100 mm (neck diameter 40 mm and the taper assumed)",
    },
    ObjectSpec {
        name: "orange",
        category: Category::Seen,
        grasp: GraspType::Spherical,
        shape: ObjectShape::Sphere { diameter_mm: 94.0 },
        size_source: "YCB 017_orange, 94 mm",
    },
    ObjectSpec {
        name: "plum",
        category: Category::Seen,
        grasp: GraspType::Pinch,
        shape: ObjectShape::Sphere { diameter_mm: 52.0 },
        size_source: "YCB 018_plum, 52 mm",
    },
    ObjectSpec {
        name: "chewing_gum_box",
        category: Category::Unseen,
        grasp: GraspType::Pinch,
        shape: ObjectShape::Cuboid {
            length_mm: 75.0,
            width_mm: 55.0,
            height_mm: 25.0,
        },
        size_source: "assumed: typical chewing-gum box (about 75 x 55 x 25 mm), lying flat",
    },
    ObjectSpec {
        name: "small_storage_box",
        category: Category::Unseen,
        grasp: GraspType::Pinch,
        shape: ObjectShape::Cuboid {
            length_mm: 150.0,
            width_mm: 100.0,
            height_mm: 70.0,
        },
        size_source: "assumed: small plastic storage box (about 150 x 100 x 70 mm)",
    },
    ObjectSpec {
        name: "purse",
        category: Category::Unseen,
        grasp: GraspType::Pinch,
        shape: ObjectShape::Cuboid {
            length_mm: 170.0,
            width_mm: 40.0,
            height_mm: 100.0,
        },
        size_source: "assumed: small purse standing on its base (about 170 x 100 x 40 mm)",
    },
    ObjectSpec {
        name: "small_chips_can",
        category: Category::Unseen,
        grasp: GraspType::Cylindrical,
        shape: ObjectShape::Cylinder {
            diameter_mm: 75.0,
            height_mm: 105.0,
            may_lie: true,
        },
        size_source: "assumed: small (40 g) crisps tube, about 75 mm diameter x 105 mm",
    },
    ObjectSpec {
        name: "cup",
        category: Category::Unseen,
        grasp: GraspType::Cylindrical,
        shape: ObjectShape::Cylinder {
            diameter_mm: 80.0,
            height_mm: 95.0,
            may_lie: false,
        },
        size_source: "assumed: mug-sized cup, 80 mm diameter x 95 mm (taper and handle ignored)",
    },
    ObjectSpec {
        name: "coffee_can",
        category: Category::Unseen,
        grasp: GraspType::Cylindrical,
        shape: ObjectShape::Cylinder {
            diameter_mm: 100.0,
            height_mm: 140.0,
            may_lie: true,
        },
        size_source:
            "assumed: ground-coffee can, about 100 mm diameter x 140 mm (cf. YCB 002 102 x 139 mm)",
    },
    ObjectSpec {
        name: "peach_can",
        category: Category::Unseen,
        grasp: GraspType::Cylindrical,
        shape: ObjectShape::Cylinder {
            diameter_mm: 76.0,
            height_mm: 113.0,
            may_lie: true,
        },
        size_source: "assumed: 415 g fruit can (300 x 407 can size, 76 x 113 mm)",
    },
    ObjectSpec {
        name: "chilli_can",
        category: Category::Unseen,
        grasp: GraspType::Cylindrical,
        shape: ObjectShape::Cylinder {
            diameter_mm: 73.0,
            height_mm: 110.0,
            may_lie: true,
        },
        size_source: "assumed: 400 g food can, 73 x 110 mm",
    },
];

/// Comma-separated list of the catalogue's names.
pub fn known_names() -> String {
    CATALOGUE
        .iter()
        .map(|o| o.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Looks an object up by name (case-insensitive; `-` and spaces are read as `_`).
pub fn object_by_name(name: &str) -> Result<&'static ObjectSpec, SimError> {
    let key: String = name
        .trim()
        .chars()
        .map(|c| match c {
            '-' | ' ' => '_',
            c => c.to_ascii_lowercase(),
        })
        .collect();
    CATALOGUE
        .iter()
        .find(|o| o.name == key)
        .ok_or_else(|| SimError::UnknownObject {
            name: name.to_string(),
            known: known_names(),
        })
}

/// The objects of a named set: `seen`, `unseen` or `all`.
pub fn object_set(name: &str) -> Result<Vec<&'static ObjectSpec>, SimError> {
    let filter: fn(&ObjectSpec) -> bool = match name.trim().to_ascii_lowercase().as_str() {
        "seen" => |o| o.category == Category::Seen,
        "unseen" => |o| o.category == Category::Unseen,
        "all" => |_| true,
        _ => {
            return Err(SimError::UnknownSet {
                name: name.to_string(),
            })
        }
    };
    Ok(CATALOGUE.iter().filter(|o| filter(o)).collect())
}

/// Parses a comma-separated list of object names (duplicates removed, order kept).
pub fn parse_object_list(list: &str) -> Result<Vec<&'static ObjectSpec>, SimError> {
    let mut out: Vec<&'static ObjectSpec> = Vec::new();
    for part in list.split(',').filter(|p| !p.trim().is_empty()) {
        let o = object_by_name(part)?;
        if !out.iter().any(|x| x.name == o.name) {
            out.push(o);
        }
    }
    if out.is_empty() {
        return Err(crate::error::invalid(
            "objects",
            "a comma-separated list of object names",
            format!("{list:?}"),
        ));
    }
    Ok(out)
}

impl ObjectSpec {
    /// Whether the object can rest lying on its side.
    pub fn may_lie(&self) -> bool {
        matches!(self.shape, ObjectShape::Cylinder { may_lie: true, .. })
    }

    /// The object's solids in its resting frame: origin at the contact point on the table,
    /// z up, m. `lying` only matters for cylinders that may lie.
    pub fn parts(&self, lying: bool) -> Vec<(Shape, Pose)> {
        let at = |z: f64, rotation: Rot3| Pose {
            rotation,
            translation_m: [0.0, 0.0, z],
        };
        match self.shape {
            ObjectShape::Sphere { diameter_mm } => {
                let r = diameter_mm / 2000.0;
                vec![(Shape::Sphere { radius_m: r }, at(r, Rot3::IDENTITY))]
            }
            ObjectShape::Ellipsoid {
                length_mm,
                width_mm,
                height_mm,
            } => {
                let s: Vec3 = [length_mm / 2000.0, width_mm / 2000.0, height_mm / 2000.0];
                vec![(
                    Shape::Ellipsoid { semi_axes_m: s },
                    at(s[2], Rot3::IDENTITY),
                )]
            }
            ObjectShape::Pear {
                diameter_mm,
                height_mm,
                neck_diameter_mm,
            } => {
                let r1 = diameter_mm / 2000.0;
                let r2 = neck_diameter_mm / 2000.0;
                let h = height_mm / 1000.0;
                let (c1, c2) = (r1, h - r2);
                (0..PEAR_SPHERES)
                    .map(|i| {
                        let t = i as f64 / (PEAR_SPHERES - 1) as f64;
                        let r = r1 + t * (r2 - r1);
                        (
                            Shape::Sphere { radius_m: r },
                            at(c1 + t * (c2 - c1), Rot3::IDENTITY),
                        )
                    })
                    .collect()
            }
            ObjectShape::Cylinder {
                diameter_mm,
                height_mm,
                may_lie,
            } => {
                let r = diameter_mm / 2000.0;
                let hh = height_mm / 2000.0;
                let shape = Shape::CappedCylinder {
                    radius_m: r,
                    half_height_m: hh,
                };
                if lying && may_lie {
                    vec![(shape, at(r, Rot3::about_y(std::f64::consts::FRAC_PI_2)))]
                } else {
                    vec![(shape, at(hh, Rot3::IDENTITY))]
                }
            }
            ObjectShape::Cuboid {
                length_mm,
                width_mm,
                height_mm,
            } => {
                let h: Vec3 = [length_mm / 2000.0, width_mm / 2000.0, height_mm / 2000.0];
                vec![(
                    Shape::Cuboid { half_extents_m: h },
                    at(h[2], Rot3::IDENTITY),
                )]
            }
        }
    }

    /// Radius of the object's footprint circle about its contact point (for non-overlapping
    /// placement), m.
    pub fn footprint_radius_m(&self, lying: bool) -> f64 {
        match self.shape {
            ObjectShape::Sphere { diameter_mm } => diameter_mm / 2000.0,
            ObjectShape::Ellipsoid {
                length_mm,
                width_mm,
                ..
            } => length_mm.max(width_mm) / 2000.0,
            ObjectShape::Pear { diameter_mm, .. } => diameter_mm / 2000.0,
            ObjectShape::Cylinder {
                diameter_mm,
                height_mm,
                may_lie,
            } => {
                if lying && may_lie {
                    diameter_mm.hypot(height_mm) / 2000.0
                } else {
                    diameter_mm / 2000.0
                }
            }
            ObjectShape::Cuboid {
                length_mm,
                width_mm,
                ..
            } => length_mm.hypot(width_mm) / 2000.0,
        }
    }

    /// Height of the object's geometric centre above the table in the resting pose, m
    /// (the centre of its bounding box).
    pub fn centre_height_m(&self, lying: bool) -> f64 {
        match self.shape {
            ObjectShape::Sphere { diameter_mm } => diameter_mm / 2000.0,
            ObjectShape::Ellipsoid { height_mm, .. } => height_mm / 2000.0,
            ObjectShape::Pear { height_mm, .. } => height_mm / 2000.0,
            ObjectShape::Cylinder {
                diameter_mm,
                height_mm,
                may_lie,
            } => {
                if lying && may_lie {
                    diameter_mm / 2000.0
                } else {
                    height_mm / 2000.0
                }
            }
            ObjectShape::Cuboid { height_mm, .. } => height_mm / 2000.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifteen_objects_seven_seen_unique_names() {
        assert_eq!(object_set("seen").unwrap().len(), 7);
        assert_eq!(object_set("unseen").unwrap().len(), 8);
        assert_eq!(object_set("ALL").unwrap().len(), 15);
        let mut names: Vec<_> = CATALOGUE.iter().map(|o| o.name).collect();
        names.dedup();
        assert_eq!(names.len(), 15);
    }

    #[test]
    fn lookup_normalises_and_rejects_unknown() {
        assert_eq!(object_by_name("Chilli-Can").unwrap().name, "chilli_can");
        assert_eq!(
            object_by_name("small chips can").unwrap().name,
            "small_chips_can"
        );
        let err = object_by_name("tomato").unwrap_err().to_string();
        assert!(err.contains("tomato") && err.contains("banana"), "{err}");
        assert!(object_set("fruit").is_err());
        assert!(parse_object_list(" , ").is_err());
        let l = parse_object_list("apple,pear,apple").unwrap();
        assert_eq!(l.len(), 2);
    }

    #[test]
    fn parts_rest_on_the_table() {
        // The lowest point of every part set is at z = 0 (touching the table), within 1e-9 m.
        for o in &CATALOGUE {
            for lying in [false, true] {
                let parts = o.parts(lying);
                let lowest = parts
                    .iter()
                    .map(|(s, p)| {
                        let c = p.translation_m[2];
                        match *s {
                            Shape::Sphere { radius_m } => c - radius_m,
                            Shape::Ellipsoid { semi_axes_m } => c - semi_axes_m[2],
                            Shape::CappedCylinder {
                                radius_m,
                                half_height_m,
                            } => {
                                // Extent of the local z axis' direction along world z.
                                let az = p.rotation.0[2][2].abs();
                                c - (half_height_m * az + radius_m * (1.0 - az * az).sqrt())
                            }
                            Shape::Cuboid { half_extents_m } => c - half_extents_m[2],
                        }
                    })
                    .fold(f64::INFINITY, f64::min);
                assert!(lowest.abs() < 1e-9, "{} lying={lying}: {lowest}", o.name);
            }
        }
    }

    #[test]
    fn the_pear_tapers_without_a_crease() {
        // YCB's 66.2 × 100 mm; adjacent spheres meet at a fold of about 30° at most (the angle
        // between their normals on the circle where they meet: cos = (r₁² + r₂² − d²) / (2 r₁ r₂)).
        let pear = object_by_name("pear").unwrap();
        let spheres: Vec<(f64, f64)> = pear
            .parts(false)
            .iter()
            .map(|(s, p)| match *s {
                Shape::Sphere { radius_m } => (p.translation_m[2], radius_m),
                _ => panic!("the pear is made of spheres"),
            })
            .collect();
        assert_eq!(spheres.len(), PEAR_SPHERES);
        let top = spheres.iter().map(|(c, r)| c + r).fold(0.0, f64::max);
        let widest = spheres.iter().map(|&(_, r)| 2.0 * r).fold(0.0, f64::max);
        assert!((top - 0.100).abs() < 1e-9, "height {top}");
        assert!((widest - 0.0662).abs() < 1e-9, "diameter {widest}");
        for w in spheres.windows(2) {
            let ((c1, r1), (c2, r2)) = (w[0], w[1]);
            let d = c2 - c1;
            assert!(d > 0.0 && d < r1 + r2, "the spheres overlap: {w:?}");
            let fold = ((r1 * r1 + r2 * r2 - d * d) / (2.0 * r1 * r2))
                .acos()
                .to_degrees();
            assert!(fold < 31.0, "fold {fold:.1}° between {w:?}");
        }
    }
}

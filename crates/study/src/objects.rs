//! The object table: the paper's 15 objects (Section II-A) built in, overridable by a CSV.
//!
//! Seen/unseen follows the paper: the 7 YCB objects are *seen*, the 8 everyday objects
//! *unseen*. The paper gives mass, dimensions and material only in a figure that is not in
//! the LaTeX source, so:
//!
//! * the 7 YCB objects carry the values published for the YCB set (Calli et al. 2015,
//!   "Benchmarking in manipulation research…", object table; `source = "YCB"`);
//! * the 8 others carry **typical values for such an object**, not measurements of the
//!   paper's items (`source = "typical"`). Replace them with your own by `--object-table FILE`.
//!
//! Grasp types are not listed per object in the paper. The assignment here follows Calli
//! et al.'s grasp taxonomy and the objects' shapes, with five objects per type — which is
//! what Table I's values imply: every Grasping/Maintaining cell is a multiple of 1/3 %,
//! i.e. 5 objects × 10 participants × 3 trials = 150 scores in half steps (see
//! `paper::table_one_consistency`). Two assignments are judgement calls and flagged
//! `assumed` in the notes: the banana (cylindrical) and the peach can (spherical: a squat
//! can held in a whole-hand spherical grip).
//!
//! Objects CSV columns: `object,seen,grasp_type,mass_g,dimensions_mm,material,source,notes`
//! (`seen` is `seen`/`unseen` or `true`/`false`; `mass_g` may be empty).

use crate::csv::{self, Header};
use crate::trial::{normalise_id, GraspType};
use crate::StudyError;

/// One object of the study.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ObjectInfo {
    /// Object id (lower-case, `_` for spaces), e.g. `chewing_gum_box`.
    pub id: String,
    /// Whether the object is *seen* (from YCB) or *unseen* (Section II-A).
    pub seen: bool,
    /// Grasp type the object is meant to be grasped with.
    pub grasp_type: GraspType,
    /// Mass in grams, if known.
    pub mass_g: Option<f64>,
    /// Dimensions in mm as text (e.g. `75` for a diameter, `36 x 190`).
    pub dimensions_mm: String,
    /// Material.
    pub material: String,
    /// Where the values come from (`YCB`, `typical`, or a user's note).
    pub source: String,
    /// Remarks (e.g. why a grasp type was assumed).
    pub notes: String,
}

impl ObjectInfo {
    /// Human-readable name: the id with spaces.
    pub fn title(&self) -> String {
        self.id.replace('_', " ")
    }
}

#[allow(clippy::too_many_arguments)]
fn obj(
    id: &str,
    seen: bool,
    grasp_type: GraspType,
    mass_g: f64,
    dimensions_mm: &str,
    material: &str,
    source: &str,
    notes: &str,
) -> ObjectInfo {
    ObjectInfo {
        id: id.into(),
        seen,
        grasp_type,
        mass_g: Some(mass_g),
        dimensions_mm: dimensions_mm.into(),
        material: material.into(),
        source: source.into(),
        notes: notes.into(),
    }
}

/// The paper's 15 objects with the values described in the module documentation.
pub fn builtin_objects() -> Vec<ObjectInfo> {
    use GraspType::{Cylindrical as C, Pinch as P, Spherical as S};
    vec![
        // Seen: YCB (Calli et al. 2015). YCB fruit are plastic replicas.
        obj(
            "strawberry",
            true,
            P,
            18.0,
            "43.8 x 55",
            "plastic (replica)",
            "YCB 012",
            "",
        ),
        obj(
            "plum",
            true,
            P,
            25.0,
            "52",
            "plastic (replica)",
            "YCB 018",
            "",
        ),
        obj(
            "softball",
            true,
            S,
            191.0,
            "96",
            "leather-covered ball",
            "YCB 054",
            "",
        ),
        obj(
            "apple",
            true,
            S,
            68.0,
            "75",
            "plastic (replica)",
            "YCB 013",
            "",
        ),
        obj(
            "pear",
            true,
            S,
            49.0,
            "66.2 x 100",
            "plastic (replica)",
            "YCB 016",
            "",
        ),
        obj(
            "orange",
            true,
            S,
            47.0,
            "73",
            "plastic (replica), smooth",
            "YCB 017",
            "",
        ),
        obj(
            "banana",
            true,
            C,
            66.0,
            "36 x 190",
            "plastic (replica)",
            "YCB 011",
            "grasp type assumed",
        ),
        // Unseen: typical values, not the paper's measurements.
        obj(
            "chewing_gum_box",
            false,
            P,
            30.0,
            "80 x 25 x 20",
            "cardboard",
            "typical",
            "",
        ),
        obj(
            "small_storage_box",
            false,
            P,
            60.0,
            "100 x 70 x 50",
            "plastic",
            "typical",
            "",
        ),
        obj(
            "purse",
            false,
            P,
            150.0,
            "120 x 90 x 30",
            "leather/fabric",
            "typical",
            "",
        ),
        obj(
            "peach_can",
            false,
            S,
            470.0,
            "85 x 75",
            "metal (tinplate)",
            "typical",
            "grasp type assumed",
        ),
        obj(
            "small_chips_can",
            false,
            C,
            70.0,
            "75 x 105",
            "coated cardboard, smooth",
            "typical",
            "",
        ),
        obj("cup", false, C, 25.0, "80 x 95", "plastic", "typical", ""),
        obj(
            "coffee_can",
            false,
            C,
            250.0,
            "100 x 120",
            "metal, smooth",
            "typical",
            "",
        ),
        obj(
            "chilli_can",
            false,
            C,
            450.0,
            "75 x 110",
            "metal (tinplate)",
            "typical",
            "",
        ),
    ]
}

/// Header of an objects CSV.
pub const OBJECT_COLUMNS: [&str; 8] = [
    "object",
    "seen",
    "grasp_type",
    "mass_g",
    "dimensions_mm",
    "material",
    "source",
    "notes",
];

/// Parses an objects CSV (see module docs); all bad rows reported with line numbers.
pub fn parse_objects(text: &str, source: &str) -> Result<Vec<ObjectInfo>, StudyError> {
    let rows = csv::parse(text, source)?;
    let Some((head, body)) = rows.split_first() else {
        return Err(StudyError::Csv {
            file: source.into(),
            line: 1,
            message: "empty objects file".into(),
        });
    };
    let header = Header::new(head, &["object", "seen", "grasp_type"], source)?;
    let mut out: Vec<ObjectInfo> = Vec::new();
    let mut errors = Vec::new();
    for row in body {
        let bad = |message: String| StudyError::Csv {
            file: source.into(),
            line: row.line,
            message,
        };
        let id = normalise_id(header.get(row, "object"));
        let seen = match header.get(row, "seen").to_ascii_lowercase().as_str() {
            "seen" | "true" | "yes" | "1" => Ok(true),
            "unseen" | "false" | "no" | "0" => Ok(false),
            o => Err(format!("seen {o:?} is not seen/unseen")),
        };
        let gt = header.get(row, "grasp_type").parse::<GraspType>();
        let mass_s = header.get(row, "mass_g");
        let mass = if mass_s.is_empty() {
            Ok(None)
        } else {
            mass_s
                .parse::<f64>()
                .ok()
                .filter(|m| m.is_finite() && *m >= 0.0)
                .map(Some)
                .ok_or(format!("mass_g {mass_s:?} is not a non-negative number"))
        };
        match (seen, gt, mass) {
            (Ok(seen), Ok(grasp_type), Ok(mass_g)) if !id.is_empty() => {
                if out.iter().any(|o| o.id == id) {
                    errors.push(bad(format!("object {id:?} listed twice")));
                    continue;
                }
                out.push(ObjectInfo {
                    id,
                    seen,
                    grasp_type,
                    mass_g,
                    dimensions_mm: header.get(row, "dimensions_mm").into(),
                    material: header.get(row, "material").into(),
                    source: header.get(row, "source").into(),
                    notes: header.get(row, "notes").into(),
                });
            }
            (s, g, m) => {
                let mut p = Vec::new();
                if id.is_empty() {
                    p.push("object is empty".to_string());
                }
                p.extend(s.err());
                p.extend(g.err());
                p.extend(m.err());
                errors.push(bad(p.join("; ")));
            }
        }
    }
    match errors.len() {
        0 => Ok(out),
        1 => Err(errors.remove(0)),
        _ => Err(StudyError::Rows(errors)),
    }
}

/// Writes an object table as CSV text (the format [`parse_objects`] reads).
pub fn objects_csv(objects: &[ObjectInfo]) -> String {
    let mut s = csv::line(&OBJECT_COLUMNS);
    for o in objects {
        let mass = o.mass_g.map(|m| m.to_string()).unwrap_or_default();
        s += &csv::line(&[
            &o.id,
            if o.seen { "seen" } else { "unseen" },
            o.grasp_type.id(),
            &mass,
            &o.dimensions_mm,
            &o.material,
            &o.source,
            &o.notes,
        ]);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_table_matches_the_paper() {
        let objs = builtin_objects();
        assert_eq!(objs.len(), 15);
        let seen: Vec<&str> = objs
            .iter()
            .filter(|o| o.seen)
            .map(|o| o.id.as_str())
            .collect();
        let mut s = seen.clone();
        s.sort_unstable();
        assert_eq!(
            s,
            [
                "apple",
                "banana",
                "orange",
                "pear",
                "plum",
                "softball",
                "strawberry"
            ]
        );
        for g in GraspType::ALL {
            assert_eq!(objs.iter().filter(|o| o.grasp_type == g).count(), 5, "{g}");
        }
    }

    #[test]
    fn csv_round_trip_and_errors() {
        let objs = builtin_objects();
        let back = parse_objects(&objects_csv(&objs), "o.csv").unwrap();
        assert_eq!(back, objs);
        let err = parse_objects("object,seen,grasp_type\nx,maybe,pinch\n", "o.csv")
            .unwrap_err()
            .to_string();
        assert!(err.contains("o.csv:2: seen \"maybe\""), "{err}");
    }
}

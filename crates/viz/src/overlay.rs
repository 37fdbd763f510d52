//! The label overlay: what Algorithm 1 decided about each pixel, drawn over the shaded depth
//! image, with the PCA centroids (step 6), the scene graph G_t, the target of eq. 14, its
//! distance, τ and S_{t+1} of eq. 15 written on it.

use exograsp_core::{
    DepthImage, Detection, Intrinsics, Status, LABEL_CLUSTER0, LABEL_NOISE, LABEL_PLANE,
};

use crate::color::{cluster_color, label_color, Rgb};
use crate::error::VizError;
use crate::font::{draw_label, text_height};
use crate::image::RgbImage;
use crate::shade::shaded_depth;

/// Which edges of the scene graph G_t to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EdgeStyle {
    /// None.
    None,
    /// The edges that end at the target (default: the ones that matter for eq. 14).
    #[default]
    FromTarget,
    /// Every edge.
    All,
}

/// How the overlay looks. `Default` is what `exograsp render` uses.
#[derive(Debug, Clone, PartialEq)]
pub struct OverlayStyle {
    /// Opacity of plane π* pixels. Default 0.35.
    pub plane_alpha: f32,
    /// Opacity of DBSCAN noise pixels. Default 0.3.
    pub noise_alpha: f32,
    /// Opacity of cluster pixels. Default 0.55.
    pub cluster_alpha: f32,
    /// Draw each cluster's outline (label boundary) opaque. Default true.
    pub outlines: bool,
    /// Scene graph edges to draw. Default [`EdgeStyle::FromTarget`].
    pub edges: EdgeStyle,
    /// Font scale of the captions (1 = 5×7 px glyphs). Default 2.
    pub text_scale: u32,
}

impl Default for OverlayStyle {
    fn default() -> Self {
        Self {
            plane_alpha: 0.35,
            noise_alpha: 0.3,
            cluster_alpha: 0.55,
            outlines: true,
            edges: EdgeStyle::FromTarget,
            text_scale: 2,
        }
    }
}

/// Words written on the overlay besides the detection itself.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OverlayInfo {
    /// First caption line, e.g. the frame's name.
    pub title: String,
    /// The trigger distance τ of eq. 15 (`control.tau_mm`), mm, if it should be shown.
    pub tau_mm: Option<f64>,
}

/// Projects a camera-frame point (mm) to pixel coordinates with the pinhole model (eq. 2), or
/// `None` behind the camera.
pub fn project(intrinsics: &Intrinsics, p_mm: [f64; 3]) -> Option<(f64, f64)> {
    (p_mm[2] > 1e-6).then(|| {
        (
            intrinsics.fx * p_mm[0] / p_mm[2] + intrinsics.cx,
            intrinsics.fy * p_mm[1] / p_mm[2] + intrinsics.cy,
        )
    })
}

/// Renders the overlay of one frame:
/// 1. the shaded depth image ([`shaded_depth`]);
/// 2. label colours blended over it (plane blue, noise grey, cluster k its own colour);
/// 3. cluster outlines: cluster pixels with a 4-neighbour of another label, opaque (the target's
///    in yellow, two pixels wide);
/// 4. the target's pixel box, the scene graph edges, each centroid projected by eq. 2 as a
///    cross with its id;
/// 5. captions: `info.title`, then status, plane support, clusters, the target's distance ‖g‖,
///    z_o, τ and S_{t+1}.
///
/// `labels` is the per-pixel label image of the frame ([`exograsp_core::Detector::label_image`]).
pub fn render_overlay(
    depth: &DepthImage,
    intrinsics: &Intrinsics,
    labels: &[u16],
    detection: &Detection,
    info: &OverlayInfo,
    style: &OverlayStyle,
) -> Result<RgbImage, VizError> {
    let (w, h) = (depth.width as usize, depth.height as usize);
    if labels.len() != w * h {
        return Err(VizError::Size {
            what: "label image",
            expected: format!("{} labels ({}x{})", w * h, w, h),
            got: labels.len().to_string(),
        });
    }
    let mut img = shaded_depth(depth, intrinsics)?;
    let target_label = detection.target.map(|t| LABEL_CLUSTER0 as u32 + t.id);
    // 2. Label colours.
    for i in 0..w * h {
        let l = labels[i];
        let alpha = match l {
            0 => continue,
            LABEL_PLANE => style.plane_alpha,
            LABEL_NOISE => style.noise_alpha,
            _ => style.cluster_alpha,
        };
        let c = label_color(l).over(
            Rgb([img.data[3 * i], img.data[3 * i + 1], img.data[3 * i + 2]]),
            alpha,
        );
        img.data[3 * i..3 * i + 3].copy_from_slice(&c.0);
    }
    // 3. Outlines.
    if style.outlines {
        for v in 0..h {
            for u in 0..w {
                let l = labels[v * w + u];
                if l < LABEL_CLUSTER0 {
                    continue;
                }
                let differs = |du: isize, dv: isize| {
                    let (uu, vv) = (u as isize + du, v as isize + dv);
                    uu < 0
                        || vv < 0
                        || uu >= w as isize
                        || vv >= h as isize
                        || labels[vv as usize * w + uu as usize] != l
                };
                if differs(1, 0) || differs(-1, 0) || differs(0, 1) || differs(0, -1) {
                    let is_target = Some(u32::from(l)) == target_label;
                    let c = if is_target {
                        Rgb::TARGET
                    } else {
                        label_color(l)
                    };
                    img.put(u as i64, v as i64, c);
                    if is_target {
                        for (du, dv) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                            img.put(u as i64 + du, v as i64 + dv, c);
                        }
                    }
                }
            }
        }
    }
    // 4. Target box, edges, centroids.
    let centre_of = |id: u32| -> Option<(i64, i64)> {
        let c = detection.clusters.iter().find(|c| c.id == id)?;
        let (x, y) = project(intrinsics, c.centroid_mm)?;
        Some((x.round() as i64, y.round() as i64))
    };
    if let Some(t) = detection.target {
        if let Some(c) = detection.clusters.iter().find(|c| c.id == t.id) {
            let b = c.bbox_px;
            img.rect(
                i64::from(b[0]) - 3,
                i64::from(b[1]) - 3,
                i64::from(b[2]) + 3,
                i64::from(b[3]) + 3,
                Rgb::TARGET,
                1,
            );
        }
    }
    for e in &detection.edges {
        let on_target = detection.target.is_some_and(|t| t.id == e.a || t.id == e.b);
        let draw = match style.edges {
            EdgeStyle::None => false,
            EdgeStyle::FromTarget => on_target,
            EdgeStyle::All => true,
        };
        if let (true, Some(a), Some(b)) = (draw, centre_of(e.a), centre_of(e.b)) {
            img.line_alpha(a.0, a.1, b.0, b.1, Rgb::WHITE, 0.7);
        }
    }
    let s = style.text_scale.max(1);
    for c in &detection.clusters {
        let Some((x, y)) = centre_of(c.id) else {
            continue;
        };
        let is_target = detection.target.is_some_and(|t| t.id == c.id);
        let col = if is_target {
            Rgb::TARGET
        } else {
            cluster_color(c.id)
        };
        let r = 3 * i64::from(s);
        for k in -1..=1 {
            img.line(x - r, y + k, x + r, y + k, Rgb::BLACK);
            img.line(x + k, y - r, x + k, y + r, Rgb::BLACK);
        }
        img.line(x - r + 1, y, x + r - 1, y, col);
        img.line(x, y - r + 1, x, y + r - 1, col);
        if is_target {
            img.circle(x, y, 4 * r, Rgb::TARGET, 2);
        }
        draw_label(
            &mut img,
            x + r + 2,
            y - r - 2,
            &format!("#{}", c.id),
            col,
            1.max(s / 2),
        );
    }
    // 5. Captions.
    let mut lines = Vec::new();
    if !info.title.is_empty() {
        lines.push((info.title.clone(), Rgb::WHITE));
    }
    let status = match detection.status {
        Status::Ok => "OK",
        Status::NoPlane => "NO PLANE",
        Status::NoObjects => "NO OBJECTS",
        Status::InvalidFrame => "INVALID FRAME",
    };
    let plane = match detection.plane {
        Some(p) => format!("PLANE {} PTS", p.inliers),
        None => "NO PLANE".to_string(),
    };
    lines.push((
        format!(
            "{status}  N={}  {plane}  {} CLUSTERS",
            detection.points,
            detection.clusters.len()
        ),
        Rgb::WHITE,
    ));
    let tau = info
        .tau_mm
        .map(|t| format!("  τ={t:.0} MM"))
        .unwrap_or_default();
    let target = match detection.target {
        Some(t) => format!(
            "TARGET #{}  D={:.0} MM  Z={:.0} MM{tau}  S={}",
            t.id, t.distance_mm, t.z_mm, detection.control_state
        ),
        None => format!("NO TARGET{tau}  S={}", detection.control_state),
    };
    lines.push((target, Rgb::TARGET));
    let lh = i64::from(text_height(s)) + 2 * i64::from(s) + 1;
    for (k, (text, col)) in lines.iter().enumerate() {
        draw_label(&mut img, 4, 4 + k as i64 * lh, text, *col, s);
    }
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_inverts_eq3() {
        let k = Intrinsics::d415_640x480();
        let (u, v, z) = (100.0, 400.0, 750.0);
        let p = [(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z];
        let (pu, pv) = project(&k, p).unwrap();
        assert!((pu - u).abs() < 1e-9 && (pv - v).abs() < 1e-9);
        assert_eq!(project(&k, [0.0, 0.0, -5.0]), None);
    }

    #[test]
    fn wrong_label_length_is_an_error() {
        let depth = DepthImage::new(4, 4, 0.001, vec![500; 16]).unwrap();
        let k = Intrinsics::d415_640x480().scaled_to(4, 4);
        let det = Detection {
            status: exograsp_core::Status::NoPlane,
            reason: None,
            points: 0,
            plane: None,
            clusters: vec![],
            edges: vec![],
            target: None,
            control_state: 90,
            timing_ms: Default::default(),
            point_weight: 1.0,
        };
        let r = render_overlay(
            &depth,
            &k,
            &[0; 15],
            &det,
            &OverlayInfo::default(),
            &OverlayStyle::default(),
        );
        assert!(matches!(r, Err(VizError::Size { .. })));
    }
}

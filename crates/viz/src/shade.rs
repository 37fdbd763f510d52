//! A shaded depth image: Lambert shading of the back-projected surface (eq. 3) under a light at
//! the camera, darkened with distance, so shapes read at a glance under the label colours.

use exograsp_core::{DepthImage, Intrinsics};

use crate::color::Rgb;
use crate::error::VizError;
use crate::image::RgbImage;

/// Raw depth values at the 2nd and 98th percentile (nearest rank,
/// [`exograsp_core::quantiles::nearest_rank`], counted in a histogram) of the valid pixels
/// (robust range of the fading), or `None` without valid pixels.
pub fn depth_range(depth: &DepthImage) -> Option<(u16, u16)> {
    let mut hist = vec![0u32; 65536];
    let mut n = 0usize;
    for &d in &depth.data {
        if d != 0 {
            hist[d as usize] += 1;
            n += 1;
        }
    }
    if n == 0 {
        return None;
    }
    let quantile = |q: f64| {
        let rank = exograsp_core::quantiles::nearest_rank(q, n) as u64;
        let mut acc = 0u64;
        for (v, &c) in hist.iter().enumerate() {
            acc += u64::from(c);
            if acc >= rank {
                return v as u16;
            }
        }
        65535
    };
    Some((quantile(0.02), quantile(0.98)))
}

/// Renders `depth` as a grey image: brightness = (0.2 + 0.8 |n·ℓ|) · fade, where n is the
/// surface normal from the cross product of the back-projected (eq. 3) horizontal and vertical
/// neighbour differences, ℓ the viewing ray (a headlamp), and fade falls linearly from 1 at the
/// near end to 0.45 at the far end of [`depth_range`]. Pixels without depth are
/// [`Rgb::NONE`]; pixels whose neighbours lack depth get the flat (facing) shade.
pub fn shaded_depth(depth: &DepthImage, intrinsics: &Intrinsics) -> Result<RgbImage, VizError> {
    let (w, h) = (depth.width as usize, depth.height as usize);
    if depth.data.len() != w * h {
        return Err(VizError::Size {
            what: "depth data",
            expected: format!("{} values ({}x{})", w * h, w, h),
            got: depth.data.len().to_string(),
        });
    }
    let mut img = RgbImage::new(depth.width, depth.height, Rgb::NONE);
    let Some((lo, hi)) = depth_range(depth) else {
        return Ok(img);
    };
    let (lo, span) = (f32::from(lo), f32::from(hi.saturating_sub(lo).max(1)));
    let unit = depth.depth_unit_m as f32 * 1000.0;
    // Back-projection (eq. 3) of every pixel, z = 0 where there is no depth: X = a_u·Z,
    // Y = b_v·Z with a_u = (u − c_x)/f_x, b_v = (v − c_y)/f_y.
    let a: Vec<f32> = (0..w)
        .map(|u| ((u as f64 - intrinsics.cx) / intrinsics.fx) as f32)
        .collect();
    let b: Vec<f32> = (0..h)
        .map(|v| ((v as f64 - intrinsics.cy) / intrinsics.fy) as f32)
        .collect();
    let z: Vec<f32> = depth.data.iter().map(|&r| f32::from(r) * unit).collect();
    let at = |u: usize, v: usize| -> [f32; 3] {
        let zz = z[v * w + u];
        [a[u] * zz, b[v] * zz, zz]
    };
    let valid = |u: usize, v: usize| z[v * w + u] > 0.0;
    let k_fade = 0.55 / span;
    for v in 0..h {
        let row = &depth.data[v * w..(v + 1) * w];
        for u in 0..w {
            let r = row[u];
            if r == 0 {
                continue;
            }
            let here = at(u, v);
            // Central differences; one-sided where a neighbour is missing; flat if both are.
            let left = u > 0 && valid(u - 1, v);
            let right = u + 1 < w && valid(u + 1, v);
            let up = v > 0 && valid(u, v - 1);
            let down = v + 1 < h && valid(u, v + 1);
            let du = match (right, left) {
                (true, true) => Some(sub(at(u + 1, v), at(u - 1, v))),
                (true, false) => Some(sub(at(u + 1, v), here)),
                (false, true) => Some(sub(here, at(u - 1, v))),
                (false, false) => None,
            };
            let dv = match (down, up) {
                (true, true) => Some(sub(at(u, v + 1), at(u, v - 1))),
                (true, false) => Some(sub(at(u, v + 1), here)),
                (false, true) => Some(sub(here, at(u, v - 1))),
                (false, false) => None,
            };
            let lambert = match (du, dv) {
                (Some(du), Some(dv)) => {
                    let n = cross(du, dv);
                    let q = dot(n, n) * dot(here, here);
                    if q > 0.0 {
                        dot(n, here).abs() / q.sqrt()
                    } else {
                        1.0
                    }
                }
                _ => 1.0,
            };
            let fade = 1.0 - ((f32::from(r) - lo) * k_fade).clamp(0.0, 0.55);
            let g = ((0.2 + 0.8 * lambert) * fade * 235.0 + 0.5) as u8;
            let i = (v * w + u) * 3;
            img.data[i..i + 3].copy_from_slice(&[g, g, g]);
        }
    }
    Ok(img)
}

#[inline]
fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
#[inline]
fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn intr(w: u32, h: u32) -> Intrinsics {
        Intrinsics {
            width: w,
            height: h,
            fx: 100.0,
            fy: 100.0,
            cx: f64::from(w) / 2.0 - 0.5,
            cy: f64::from(h) / 2.0 - 0.5,
        }
    }

    #[test]
    fn facing_plane_is_brighter_than_tilted_plane() {
        let (w, h) = (32u32, 32u32);
        // Fronto-parallel at 500 mm.
        let flat = DepthImage::new(w, h, 0.001, vec![500; (w * h) as usize]).unwrap();
        // Steep slope: depth grows 40 mm per column.
        let tilted_data: Vec<u16> = (0..h)
            .flat_map(|_| (0..w).map(|u| 500 + 40 * u as u16))
            .collect();
        let tilted = DepthImage::new(w, h, 0.001, tilted_data).unwrap();
        let a = shaded_depth(&flat, &intr(w, h)).unwrap();
        let b = shaded_depth(&tilted, &intr(w, h)).unwrap();
        let centre = |im: &RgbImage| im.get(16, 16).unwrap().0[0];
        // The flat image's fade is at its near end everywhere (range of one value).
        assert!(
            centre(&a) > centre(&b) + 40,
            "{} vs {}",
            centre(&a),
            centre(&b)
        );
    }

    #[test]
    fn holes_stay_dark_and_empty_frames_render() {
        let (w, h) = (8u32, 8u32);
        let mut data = vec![700u16; 64];
        data[9] = 0;
        let img = shaded_depth(&DepthImage::new(w, h, 0.001, data).unwrap(), &intr(w, h)).unwrap();
        assert_eq!(img.get(1, 1), Some(Rgb::NONE));
        assert_ne!(img.get(4, 4), Some(Rgb::NONE));
        let empty = DepthImage::new(w, h, 0.001, vec![0; 64]).unwrap();
        let e = shaded_depth(&empty, &intr(w, h)).unwrap();
        assert!(e.data.chunks(3).all(|p| p == Rgb::NONE.0));
    }

    #[test]
    fn range_ignores_outliers() {
        let mut data = vec![1000u16; 1000];
        data[0] = 5;
        data[1] = 60000;
        let (lo, hi) = depth_range(&DepthImage::new(100, 10, 0.001, data).unwrap()).unwrap();
        assert_eq!((lo, hi), (1000, 1000));
    }
}

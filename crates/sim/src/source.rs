//! The simulator as a live depth source: [`ApproachSource`] renders one sequence of an
//! [`ApproachSpec`] frame by frame as it is read (nothing is rendered ahead), and keeps the
//! ground truth of the frame it returned last as a side channel.

use exograsp_io::source::{DepthSource, Frame as SourceFrame, SourceError};

use crate::truth::GroundTruth;
use crate::{ApproachSequence, ApproachSpec, SimError};

/// Sequence `index` of an [`ApproachSpec`] as an [`exograsp_io::DepthSource`]: frame n has
/// frame number n and timestamp n / fps (the sequence's own clock), and its origin is
/// `sim:SEQUENCE#n`. After each frame [`Self::truth`] and [`Self::labels`] describe it.
#[derive(Debug, Clone)]
pub struct ApproachSource {
    spec: ApproachSpec,
    index: usize,
    sequence: ApproachSequence,
    name: String,
    next: usize,
    truth: Option<GroundTruth>,
    labels: Vec<u16>,
}

impl ApproachSource {
    /// Draws sequence `index` of `spec` (its scene and trajectory; frames are rendered by
    /// [`DepthSource::next_frame`]).
    pub fn new(spec: ApproachSpec, index: usize) -> Result<Self, SimError> {
        spec.approach.validate()?;
        spec.sensor.validate()?;
        spec.intrinsics.validate()?;
        let sequence = spec.sequence(index)?;
        Ok(Self {
            name: spec.sequence_name(index),
            spec,
            index,
            sequence,
            next: 0,
            truth: None,
            labels: Vec::new(),
        })
    }

    /// After the sequence the camera stays at its last pose for `frames` more frames (rendered
    /// each with its own noise): a wearer holding still.
    pub fn with_dwell(mut self, frames: usize) -> Self {
        let fps = self.spec.approach.fps;
        self.sequence.dwell(frames, fps);
        self
    }

    /// The drawn sequence (scene, trajectory, phases).
    pub fn sequence(&self) -> &ApproachSequence {
        &self.sequence
    }

    /// The spec the sequence was drawn from.
    pub fn spec(&self) -> &ApproachSpec {
        &self.spec
    }

    /// Frames in the sequence.
    pub fn frames(&self) -> usize {
        self.sequence.poses.len()
    }

    /// Ground truth of the frame returned last (`None` before the first); its `sequence` field
    /// holds the protocol, phase, approached object and true distance.
    pub fn truth(&self) -> Option<&GroundTruth> {
        self.truth.as_ref()
    }

    /// Label image of the frame returned last (0 none, 1 table, 2 background, 10 + k object k;
    /// empty before the first).
    pub fn labels(&self) -> &[u16] {
        &self.labels
    }
}

impl DepthSource for ApproachSource {
    fn next_frame(&mut self) -> Result<Option<SourceFrame>, SourceError> {
        let i = self.next;
        if i >= self.sequence.poses.len() {
            self.truth = None;
            self.labels.clear();
            return Ok(None);
        }
        self.next += 1;
        let origin = format!("sim:{}#{i}", self.name);
        let f = self
            .spec
            .frame(self.index, &self.sequence, i)
            .map_err(|e| SourceError {
                origin: origin.clone(),
                message: e.to_string(),
                recoverable: false,
            })?;
        let timestamp_s = self
            .sequence
            .times_s
            .get(i)
            .copied()
            .unwrap_or(i as f64 / self.spec.approach.fps);
        self.truth = Some(f.truth);
        self.labels = f.label;
        Ok(Some(SourceFrame {
            depth: f.depth,
            intrinsics: self.spec.intrinsics,
            color: None,
            frame_number: i as u64,
            timestamp_s,
            origin,
        }))
    }

    fn nominal_fps(&self) -> Option<f64> {
        Some(self.spec.approach.fps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{d415_intrinsics, object_by_name, ApproachConfig, Protocol, SceneConfig};

    fn spec() -> ApproachSpec {
        ApproachSpec {
            scene: SceneConfig {
                min_objects: 1,
                ..SceneConfig::default()
            },
            approach: ApproachConfig {
                protocol: Protocol::Grasp,
                distractors: (1, 2),
                ..ApproachConfig::default()
            },
            sensor: crate::SensorModel::d415(),
            intrinsics: d415_intrinsics(96, 72).unwrap(),
            min_visible_px: 20,
            seed: 4,
            approached: vec![object_by_name("cup").unwrap()],
        }
    }

    #[test]
    fn the_source_renders_the_sequence_frame_by_frame_with_its_truth() {
        let s = spec();
        let mut src = ApproachSource::new(s.clone(), 0).unwrap();
        assert!(src.truth().is_none());
        assert_eq!(src.nominal_fps(), Some(10.0));
        let seq = s.sequence(0).unwrap();
        assert_eq!(src.sequence(), &seq);
        let mut n = 0;
        while let Some(f) = src.next_frame().unwrap() {
            assert_eq!(f.frame_number, n as u64);
            assert!((f.timestamp_s - n as f64 / 10.0).abs() < 1e-12);
            assert_eq!(f.origin, format!("sim:seq_000_cup#{n}"));
            // The same frame as the set writer's.
            if n % 25 == 0 {
                let g = s.frame(0, &seq, n).unwrap();
                assert_eq!(f.depth, g.depth);
                assert_eq!(src.truth(), Some(&g.truth));
                assert_eq!(src.labels(), &g.label[..]);
            }
            let t = src.truth().unwrap().sequence.as_ref().unwrap();
            assert_eq!((t.frame_index, t.protocol), (n, Protocol::Grasp));
            assert!(t.grasp_expected);
            n += 1;
        }
        assert_eq!(n, src.frames());
        assert!(src.truth().is_none());
        assert!(src.next_frame().unwrap().is_none());
    }

    #[test]
    fn bad_specs_are_refused_up_front() {
        let mut s = spec();
        s.approach.timing.hold_s = crate::scene::Range::new(-3.0, 3.0);
        let e = ApproachSource::new(s, 0).unwrap_err().to_string();
        assert!(e.contains("hold_s"), "{e}");
        assert!(ApproachSource::new(spec(), 1).is_err());
    }
}

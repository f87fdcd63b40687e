//! The CPVV schedule: which virtual vertices each frame re-projects.

use super::*;

/// Which vertices each frame projects under the CPVV policy (data, so the report can count it).
#[derive(Clone, Debug)]
pub struct CpvvSchedule {
    params: CpvvParams,
    constant: Vec<bool>,
    last_frame: Vec<Option<u32>>,
    last_eye: Vec<DVec3>,
}

/// Per-frame schedule counts.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ScheduleCounts {
    pub frame: u32,
    pub total: usize,
    pub constant: usize,
    pub projected: usize,
}

impl CpvvSchedule {
    pub fn new(mesh: &VirtualMesh, params: CpvvParams) -> Self {
        let n = mesh.vertex_count();
        Self {
            params,
            constant: mesh.cpvv.clone(),
            last_frame: vec![None; n],
            last_eye: vec![DVec3::ZERO; n],
        }
    }

    /// The vertices frame `frame` (camera at `eye`) must project, recording them as projected.
    pub fn vertices_for_frame(&mut self, frame: u32, eye: DVec3) -> Vec<u32> {
        let p = self.params;
        let mut out = Vec::new();
        for v in 0..self.constant.len() {
            let due = !p.enabled
                || self.constant[v]
                || match self.last_frame[v] {
                    None => true,
                    Some(last) => {
                        frame.saturating_sub(last) >= p.refresh_every
                            || frame < last
                            || (p.move_threshold > 0.0
                                && (eye - self.last_eye[v]).length() > p.move_threshold)
                    }
                };
            if due {
                self.last_frame[v] = Some(frame);
                self.last_eye[v] = eye;
                out.push(v as u32);
            }
        }
        out
    }

    /// Records every vertex as projected at `frame` from `eye` (the error rule's refinement
    /// projected them all).
    pub fn mark_projected(&mut self, frame: u32, eye: DVec3) {
        self.last_frame.fill(Some(frame));
        self.last_eye.fill(eye);
    }

    pub fn counts(&self, frame: u32, projected: usize) -> ScheduleCounts {
        ScheduleCounts {
            frame,
            total: self.constant.len(),
            constant: self.constant.iter().filter(|&&c| c).count(),
            projected,
        }
    }
}

//! The [`Host`] trait: services the VM calls out to (textures, shadow rays, secondary rays,
//! radiosity, the lights). [`TestHost`](crate::TestHost) is a small deterministic one for tests.
//!
//! Every method works on one packet at a time: slices hold one value per lane (the packet's
//! width), `active` says which lanes the call is for. Outputs of inactive lanes are ignored.
//! Default methods describe an empty scene (black textures, nothing occludes, no lights), so an
//! embedder implements only the services its programs use (see
//! [`Program::services`](crate::Program::services)).

/// Three lane slices, one per component of a vector.
pub type Vec3Lanes<'a> = [&'a [f32]; 3];
/// Three mutable lane slices, one per component of a vector.
pub type Vec3LanesMut<'a> = [&'a mut [f32]; 3];

/// The services a renderer provides to shader programs.
pub trait Host {
    /// Filtered RGBA lookup of texture slot `tex` (an index into the program's
    /// [`textures`](crate::Program::textures)) at `(u, v)` with filter footprint `width`.
    fn texture(
        &mut self,
        tex: u32,
        active: &[bool],
        uv: [&[f32]; 2],
        width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        let _ = (tex, active, uv, width);
        for o in out {
            o.fill(0.0);
        }
    }

    /// Shadow rays: `out[i]` is true where nothing blocks the segment from `p` along the unit
    /// direction `l` up to distance `dist`.
    fn visible(
        &mut self,
        active: &[bool],
        p: Vec3Lanes,
        l: Vec3Lanes,
        dist: &[f32],
        out: &mut [bool],
    ) {
        let _ = (active, p, l, dist);
        out.fill(true);
    }

    /// Secondary rays: radiance arriving at `o` from direction `dir` (the host shades what the
    /// ray hits and limits the depth).
    fn trace(&mut self, active: &[bool], o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        let _ = (active, o, dir);
        for c in out {
            c.fill(0.0);
        }
    }

    /// The radiosity solution at the shaded point `p` with normal `n`.
    fn radiosity(&mut self, active: &[bool], p: Vec3Lanes, n: Vec3Lanes, out: Vec3LanesMut) {
        let _ = (active, p, n);
        for c in out {
            c.fill(0.0);
        }
    }

    /// The number of lights the light loop visits.
    fn light_count(&mut self) -> u32 {
        0
    }

    /// Samples light `index[i]` (an integer-valued float) as seen from `p` with normal `n`:
    /// writes the unit direction to the sampled point, the light arriving (`Cl`) and the
    /// distance to it.
    #[allow(clippy::too_many_arguments)]
    fn light_sample(
        &mut self,
        active: &[bool],
        index: &[f32],
        p: Vec3Lanes,
        n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
    ) {
        let _ = (active, index, p, n);
        for c in l.into_iter().chain(cl) {
            c.fill(0.0);
        }
        dist.fill(0.0);
    }
}

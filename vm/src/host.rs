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
    /// writes the unit direction to the sampled point, the light arriving (`Cl`), the
    /// distance to it and the solid-angle density of the direction (`+Inf` for lights a
    /// direction cannot find, such as point and directional lights). This default (no lights)
    /// writes zeros, the density included.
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
        pdf: &mut [f32],
    ) {
        let _ = (active, index, p, n);
        for c in l.into_iter().chain(cl) {
            c.fill(0.0);
        }
        dist.fill(0.0);
        pdf.fill(0.0);
    }

    /// Samples one light drawn from all of them, for choice `slot[i]` (0, 1, … of the
    /// shading point `p` with normal `n`; an integer-valued float) with a probability that
    /// follows the lights' importance there: writes what [`Host::light_sample`] writes for
    /// the drawn light, with `Cl` divided by the probability of the draw and the density
    /// multiplied by it, so that the sample estimates the light of every light at once. This
    /// default (no lights) writes zeros, the density included.
    #[allow(clippy::too_many_arguments)]
    fn light_pick(
        &mut self,
        active: &[bool],
        slot: &[f32],
        p: Vec3Lanes,
        n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        let _ = (active, slot, p, n);
        for c in l.into_iter().chain(cl) {
            c.fill(0.0);
        }
        dist.fill(0.0);
        pdf.fill(0.0);
    }

    /// A secondary ray the shader sampled: radiance arriving at `o` from direction `dir`,
    /// where `dir` was drawn with solid-angle density `pdf` about the normal `n`. A host with
    /// light sampling weights the light the ray finds on emitters against it (multiple
    /// importance sampling); this default traces it as [`Host::trace`] does.
    fn bounce(
        &mut self,
        active: &[bool],
        o: Vec3Lanes,
        dir: Vec3Lanes,
        n: Vec3Lanes,
        pdf: &[f32],
        out: Vec3LanesMut,
    ) {
        let _ = (n, pdf);
        self.trace(active, o, dir, out);
    }

    /// The solid-angle density with which light sampling, from the origin of the ray that hit
    /// the shaded point, picks that point (0 where the point is on no light).
    fn light_pdf(&mut self, active: &[bool], out: &mut [f32]) {
        let _ = active;
        out.fill(0.0);
    }

    /// Dimensions `dim[i]`, `dim[i] + 1` and `dim[i] + 2` of the lane's sample: numbers in
    /// `[0, 1)`, the same whenever the same dimension is asked for. This default answers the
    /// middle of the unit cube.
    fn sample(&mut self, active: &[bool], dim: &[f32], out: Vec3LanesMut) {
        let _ = (active, dim);
        for c in out {
            c.fill(0.5);
        }
    }

    /// The indirect part of the radiosity solution at the shaded point `p` with normal `n`:
    /// the light that arrived there after at least one reflection.
    fn radiosity_indirect(
        &mut self,
        active: &[bool],
        p: Vec3Lanes,
        n: Vec3Lanes,
        out: Vec3LanesMut,
    ) {
        let _ = (active, p, n);
        for c in out {
            c.fill(0.0);
        }
    }
}

//! The [`Host`] trait: services the VM calls out to (textures, shadow rays, secondary rays,
//! radiosity, the lights), and [`TestHost`], a small deterministic host for tests.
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

/// A point light of [`TestHost`].
#[derive(Clone, Debug, PartialEq)]
pub struct TestLight {
    /// Position.
    pub position: [f32; 3],
    /// Intensity (radiance arriving at distance 1).
    pub intensity: [f32; 3],
}

/// A deterministic host for tests and examples: point lights with inverse-square falloff, an
/// optional occluding plane `y = occluder_y` (a shadow ray crossing it is blocked), procedural
/// textures (`rgba = (u, v, width, 1)`), `trace` returning the direction as a colour, and a
/// constant radiosity. It counts the calls it receives.
#[derive(Clone, Debug, Default)]
pub struct TestHost {
    /// The lights.
    pub lights: Vec<TestLight>,
    /// Shadow rays crossing this plane are blocked.
    pub occluder_y: Option<f32>,
    /// What `radiosity()` returns.
    pub radiosity: [f32; 3],
    /// The number of calls per service: texture, visible, trace, radiosity, light_sample.
    pub calls: [usize; 5],
}

impl Host for TestHost {
    fn texture(
        &mut self,
        _tex: u32,
        active: &[bool],
        uv: [&[f32]; 2],
        width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        self.calls[0] += 1;
        let [r, g, b, a] = out;
        for i in 0..active.len() {
            r[i] = uv[0][i];
            g[i] = uv[1][i];
            b[i] = width[i];
            a[i] = 1.0;
        }
    }

    fn visible(
        &mut self,
        active: &[bool],
        p: Vec3Lanes,
        l: Vec3Lanes,
        dist: &[f32],
        out: &mut [bool],
    ) {
        self.calls[1] += 1;
        for i in 0..active.len() {
            out[i] = match self.occluder_y {
                None => true,
                Some(y) => {
                    let end = p[1][i] + l[1][i] * dist[i];
                    (p[1][i] - y) * (end - y) > 0.0
                }
            };
        }
    }

    fn trace(&mut self, active: &[bool], _o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        self.calls[2] += 1;
        for (c, o) in out.into_iter().enumerate() {
            o[..active.len()].copy_from_slice(&dir[c][..active.len()]);
        }
    }

    fn radiosity(&mut self, active: &[bool], _p: Vec3Lanes, _n: Vec3Lanes, out: Vec3LanesMut) {
        self.calls[3] += 1;
        for (c, o) in out.into_iter().enumerate() {
            o[..active.len()].fill(self.radiosity[c]);
        }
    }

    fn light_count(&mut self) -> u32 {
        self.lights.len() as u32
    }

    fn light_sample(
        &mut self,
        active: &[bool],
        index: &[f32],
        p: Vec3Lanes,
        _n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
    ) {
        self.calls[4] += 1;
        let [lx, ly, lz] = l;
        let [cr, cg, cb] = cl;
        for i in 0..active.len() {
            let Some(light) = self.lights.get(index[i] as usize) else {
                continue;
            };
            let d = [
                light.position[0] - p[0][i],
                light.position[1] - p[1][i],
                light.position[2] - p[2][i],
            ];
            let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let len = len2.sqrt();
            let inv = if len > 0.0 { 1.0 / len } else { 0.0 };
            lx[i] = d[0] * inv;
            ly[i] = d[1] * inv;
            lz[i] = d[2] * inv;
            let fall = if len2 > 0.0 { 1.0 / len2 } else { 0.0 };
            cr[i] = light.intensity[0] * fall;
            cg[i] = light.intensity[1] * fall;
            cb[i] = light.intensity[2] * fall;
            dist[i] = len;
        }
    }
}

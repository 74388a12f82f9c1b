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
        let n = active.len();
        match self.occluder_y {
            None => out[..n].fill(true),
            Some(y) => visible_past_plane(y, &p[1][..n], &l[1][..n], &dist[..n], &mut out[..n]),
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
        let n = active.len();
        // The light loop gives every lane the same index: one light for the whole packet.
        let first = index.first().map_or(0, |i| i.to_bits());
        if index[..n]
            .iter()
            .fold(0, |acc, i| acc | (i.to_bits() ^ first))
            == 0
        {
            if let Some(light) = self.lights.get(f32::from_bits(first) as usize) {
                let [lx, ly, lz] = l;
                let [cr, cg, cb] = cl;
                let lanes = PointLightLanes {
                    p: [&p[0][..n], &p[1][..n], &p[2][..n]],
                    l: [&mut lx[..n], &mut ly[..n], &mut lz[..n]],
                    cl: [&mut cr[..n], &mut cg[..n], &mut cb[..n]],
                    dist: &mut dist[..n],
                };
                point_light_lanes(light, lanes);
            }
            return;
        }
        let [lx, ly, lz] = l;
        let [cr, cg, cb] = cl;
        for i in 0..n {
            let Some(light) = self.lights.get(index[i] as usize) else {
                continue;
            };
            let s = point_light(light, [p[0][i], p[1][i], p[2][i]]);
            [lx[i], ly[i], lz[i]] = s.l;
            [cr[i], cg[i], cb[i]] = s.cl;
            dist[i] = s.dist;
        }
    }
}

/// What one point light gives at one point.
struct PointSample {
    l: [f32; 3],
    cl: [f32; 3],
    dist: f32,
}

/// Light `light` seen from `p`: the one formula of [`TestHost::light_sample`], lane by lane
/// in [`point_light_lanes`] and for one lane here.
#[inline(always)]
fn point_light(light: &TestLight, p: [f32; 3]) -> PointSample {
    let d = [
        light.position[0] - p[0],
        light.position[1] - p[1],
        light.position[2] - p[2],
    ];
    let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    let len = len2.sqrt();
    let inv = if len > 0.0 { 1.0 / len } else { 0.0 };
    let fall = if len2 > 0.0 { 1.0 / len2 } else { 0.0 };
    PointSample {
        l: [d[0] * inv, d[1] * inv, d[2] * inv],
        cl: [
            light.intensity[0] * fall,
            light.intensity[1] * fall,
            light.intensity[2] * fall,
        ],
        dist: len,
    }
}

/// The lanes of one `light_sample` call, all slices of one length.
struct PointLightLanes<'a> {
    p: [&'a [f32]; 3],
    l: [&'a mut [f32]; 3],
    cl: [&'a mut [f32]; 3],
    dist: &'a mut [f32],
}

/// [`point_light`] in every lane, compiled for AVX2 when the CPU has it (IEEE add, sub, mul,
/// div and sqrt only, so both builds give the same bits).
fn point_light_lanes(light: &TestLight, lanes: PointLightLanes) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        unsafe fn wide(light: &TestLight, lanes: PointLightLanes) {
            point_light_loop(light, lanes)
        }
        // Safety: the CPU has AVX2 (checked just above).
        unsafe { wide(light, lanes) };
        return;
    }
    point_light_loop(light, lanes)
}

#[inline(always)]
fn point_light_loop(light: &TestLight, lanes: PointLightLanes) {
    let PointLightLanes { p, l, cl, dist } = lanes;
    let n = dist.len();
    let [px, py, pz] = [&p[0][..n], &p[1][..n], &p[2][..n]];
    let [lx, ly, lz] = l;
    let [cr, cg, cb] = cl;
    let [lx, ly, lz] = [&mut lx[..n], &mut ly[..n], &mut lz[..n]];
    let [cr, cg, cb] = [&mut cr[..n], &mut cg[..n], &mut cb[..n]];
    for i in 0..n {
        let s = point_light(light, [px[i], py[i], pz[i]]);
        lx[i] = s.l[0];
        ly[i] = s.l[1];
        lz[i] = s.l[2];
        cr[i] = s.cl[0];
        cg[i] = s.cl[1];
        cb[i] = s.cl[2];
        dist[i] = s.dist;
    }
}

/// `out[i]`: the segment from `p` along `l` up to `dist` stays on one side of the plane
/// `y = plane` (only the y components matter), compiled for AVX2 when the CPU has it.
fn visible_past_plane(plane: f32, py: &[f32], ly: &[f32], dist: &[f32], out: &mut [bool]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        unsafe fn wide(plane: f32, py: &[f32], ly: &[f32], dist: &[f32], out: &mut [bool]) {
            visible_past_plane_loop(plane, py, ly, dist, out)
        }
        // Safety: the CPU has AVX2 (checked just above).
        unsafe { wide(plane, py, ly, dist, out) };
        return;
    }
    visible_past_plane_loop(plane, py, ly, dist, out)
}

#[inline(always)]
fn visible_past_plane_loop(plane: f32, py: &[f32], ly: &[f32], dist: &[f32], out: &mut [bool]) {
    let n = out.len();
    let (py, ly, dist) = (&py[..n], &ly[..n], &dist[..n]);
    for i in 0..n {
        let end = py[i] + ly[i] * dist[i];
        out[i] = (py[i] - plane) * (end - plane) > 0.0;
    }
}

//! The [`Host`] trait: services the VM calls out to (textures, shadow rays, secondary rays,
//! radiosity, the lights). [`TestHost`](crate::TestHost) is a small deterministic one for tests.
//!
//! Every method works on one packet at a time: slices hold one value per lane (the packet's
//! width), `active` says which lanes the call is for, as a [`LaneMask`] (bit `i` for lane `i`).
//! Outputs of inactive lanes are ignored.
//! Default methods describe an empty scene (black textures, nothing occludes, no lights), so an
//! embedder implements only the services its programs use (see
//! [`Program::services`](crate::Program::services)).

use std::ops::{BitAnd, BitOr, Not};

/// A set of lanes of one packet: bit `i` set for lane `i` (packets have at most 64 lanes,
/// [`WIDTHS`](crate::WIDTHS)). Host calls get the lanes they are for as one, and
/// [`Host::visible`] answers with one.
///
/// The VM makes it from its exec mask with one pass over the mask words per call, and the
/// answer of `visible` goes back to a mask register the same way. It replaced `&[bool]`
/// slices, converted both ways on every call and scanned lane by lane by every host
/// (`vm/benches/host_boundary.rs`; figures in `docs/vm.md`). In C it is a `uint64_t`.
///
/// ```
/// use poxel_vm::host::LaneMask;
/// let m = LaneMask::from_bits(0b1010_0110);
/// assert!(m.contains(1) && !m.contains(0));
/// assert_eq!(m.iter().collect::<Vec<_>>(), [1, 2, 5, 7]);
/// assert_eq!((m & LaneMask::first(4)).count(), 2);
/// ```
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash)]
#[repr(transparent)]
pub struct LaneMask(u64);

impl LaneMask {
    /// No lane.
    pub const NONE: LaneMask = LaneMask(0);

    /// The lanes of the set bits of `bits`.
    pub const fn from_bits(bits: u64) -> LaneMask {
        LaneMask(bits)
    }

    /// The mask as bits: bit `i` for lane `i`.
    pub const fn bits(self) -> u64 {
        self.0
    }

    /// Lanes `0..n` (every lane for `n` ≥ 64).
    pub const fn first(n: usize) -> LaneMask {
        if n >= 64 {
            LaneMask(u64::MAX)
        } else {
            LaneMask((1u64 << n) - 1)
        }
    }

    /// Whether `lane` is in the set (never for a lane ≥ 64).
    pub const fn contains(self, lane: usize) -> bool {
        lane < 64 && (self.0 >> lane) & 1 != 0
    }

    /// Adds `lane` (< 64) to the set, or removes it.
    pub fn set(&mut self, lane: usize, on: bool) {
        debug_assert!(lane < 64, "lane {lane} of a packet of at most 64");
        let bit = 1u64 << (lane & 63);
        if on {
            self.0 |= bit;
        } else {
            self.0 &= !bit;
        }
    }

    /// The number of lanes in the set.
    pub const fn count(self) -> usize {
        self.0.count_ones() as usize
    }

    /// True if no lane is in the set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The lanes in the set, ascending.
    pub fn iter(self) -> LaneIter {
        LaneIter(self.0)
    }
}

impl BitAnd for LaneMask {
    type Output = LaneMask;
    fn bitand(self, other: LaneMask) -> LaneMask {
        LaneMask(self.0 & other.0)
    }
}

impl BitOr for LaneMask {
    type Output = LaneMask;
    fn bitor(self, other: LaneMask) -> LaneMask {
        LaneMask(self.0 | other.0)
    }
}

impl Not for LaneMask {
    type Output = LaneMask;
    fn not(self) -> LaneMask {
        LaneMask(!self.0)
    }
}

impl IntoIterator for LaneMask {
    type Item = usize;
    type IntoIter = LaneIter;
    fn into_iter(self) -> LaneIter {
        self.iter()
    }
}

impl FromIterator<usize> for LaneMask {
    /// The set of the given lanes (each < 64).
    fn from_iter<I: IntoIterator<Item = usize>>(lanes: I) -> LaneMask {
        let mut m = LaneMask::NONE;
        for lane in lanes {
            m.set(lane, true);
        }
        m
    }
}

/// The lanes of a [`LaneMask`], ascending (one `trailing_zeros` per lane, none per lane
/// outside the set).
#[derive(Clone, Debug)]
pub struct LaneIter(u64);

impl Iterator for LaneIter {
    type Item = usize;
    fn next(&mut self) -> Option<usize> {
        if self.0 == 0 {
            return None;
        }
        let lane = self.0.trailing_zeros() as usize;
        self.0 &= self.0 - 1;
        Some(lane)
    }
    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.0.count_ones() as usize;
        (n, Some(n))
    }
}

impl ExactSizeIterator for LaneIter {}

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
        active: LaneMask,
        uv: [&[f32]; 2],
        width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        let _ = (tex, active, uv, width);
        for o in out {
            o.fill(0.0);
        }
    }

    /// Shadow rays: the lanes of `active` where nothing blocks the segment from `p` along the
    /// unit direction `l` up to distance `dist` (lanes outside `active` in the answer are
    /// ignored).
    fn visible(&mut self, active: LaneMask, p: Vec3Lanes, l: Vec3Lanes, dist: &[f32]) -> LaneMask {
        let _ = (p, l, dist);
        active
    }

    /// Secondary rays: radiance arriving at `o` from direction `dir` (the host shades what the
    /// ray hits and limits the depth).
    fn trace(&mut self, active: LaneMask, o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        let _ = (active, o, dir);
        for c in out {
            c.fill(0.0);
        }
    }

    /// The radiosity solution at the shaded point `p` with normal `n`.
    fn radiosity(&mut self, active: LaneMask, p: Vec3Lanes, n: Vec3Lanes, out: Vec3LanesMut) {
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
        active: LaneMask,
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
        active: LaneMask,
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
        active: LaneMask,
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
    fn light_pdf(&mut self, active: LaneMask, out: &mut [f32]) {
        let _ = active;
        out.fill(0.0);
    }

    /// Dimensions `dim[i]`, `dim[i] + 1` and `dim[i] + 2` of the lane's sample: numbers in
    /// `[0, 1)`, the same whenever the same dimension is asked for. This default answers the
    /// middle of the unit cube.
    fn sample(&mut self, active: LaneMask, dim: &[f32], out: Vec3LanesMut) {
        let _ = (active, dim);
        for c in out {
            c.fill(0.5);
        }
    }

    /// The indirect part of the radiosity solution at the shaded point `p` with normal `n`:
    /// the light that arrived there after at least one reflection.
    fn radiosity_indirect(
        &mut self,
        active: LaneMask,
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

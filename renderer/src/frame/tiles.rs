//! Tiles: the frame split into 16×16 tiles (`tile_rect`), handed out in order to the
//! threads and collected until their row of tiles is complete (`TileQueue`), so memory holds
//! a few rows of tiles ([`held_bytes`]), never the frame.

use super::samples::TilePixels;
use crate::shading::WorkerStats;
use std::collections::BTreeMap;
use std::sync::{Condvar, Mutex, MutexGuard};

/// Side of the square tiles the frame is split into for the threads.
pub const TILE: u32 = 16;

/// How far ahead of the oldest unfinished row of tiles the threads may go, in rows of tiles
/// (and at least [`AHEAD_TILES_PER_THREAD`] tiles per thread): memory holds that many rows of
/// tiles, never the frame.
pub(super) const AHEAD_ROWS: usize = 2;
/// See [`AHEAD_ROWS`].
pub(super) const AHEAD_TILES_PER_THREAD: usize = 4;

/// Tile `i` (row by row, left to right) of the rows `y0..y1` of a frame `width` wide.
pub(crate) fn tile_rect(width: u32, (y0, y1): (u32, u32), i: usize) -> (u32, u32, u32, u32) {
    let tiles_per_row = width.div_ceil(TILE) as usize;
    let (tx, ty) = (
        (i % tiles_per_row) as u32 * TILE,
        y0 + (i / tiles_per_row) as u32 * TILE,
    );
    (tx, ty, (tx + TILE).min(width), (ty + TILE).min(y1))
}

/// Every tile of the rows `y0..y1` of a frame `width` wide, in order.
pub(crate) fn tile_rects(width: u32, (y0, y1): (u32, u32)) -> Vec<(u32, u32, u32, u32)> {
    let count = width.div_ceil(TILE) as usize * (y1 - y0).div_ceil(TILE) as usize;
    (0..count).map(|i| tile_rect(width, (y0, y1), i)).collect()
}

/// A rendered tile: its pixels (and AOV values), row by row, and the counters it added.
pub(super) type Tile = (TilePixels, WorkerStats);

/// The tiles of a render, handed out in order to the threads, collected until their row of
/// tiles is complete.
pub(super) struct TileQueue {
    state: Mutex<QueueState>,
    changed: Condvar,
    total: usize,
    ahead: usize,
}

struct QueueState {
    /// The next tile to hand out.
    next: usize,
    /// Tiles from here on wait until the rows before them are taken.
    limit: usize,
    /// Finished tiles not yet taken.
    finished: BTreeMap<usize, Tile>,
    /// The consumer gave up: hand out nothing more.
    stopped: bool,
}

/// What [`TileQueue::next_row`] gives the consumer.
pub(super) enum Next {
    /// The finished tiles of the row, left to right.
    Row(Vec<Tile>),
    /// The row is unfinished: render this tile meanwhile.
    Claimed(usize),
    /// The queue was stopped.
    Stopped,
}

/// Stops the queue if the thread unwinds.
pub(super) struct StopOnPanic<'a>(pub(super) &'a TileQueue);

impl Drop for StopOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.stop();
        }
    }
}

impl TileQueue {
    pub(super) fn new(total: usize, ahead: usize) -> TileQueue {
        TileQueue {
            state: Mutex::new(QueueState {
                next: 0,
                limit: ahead.min(total),
                finished: BTreeMap::new(),
                stopped: false,
            }),
            changed: Condvar::new(),
            total,
            ahead,
        }
    }

    fn lock(&self) -> MutexGuard<'_, QueueState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn wait<'a>(&self, s: MutexGuard<'a, QueueState>) -> MutexGuard<'a, QueueState> {
        self.changed.wait(s).unwrap_or_else(|e| e.into_inner())
    }

    /// The next tile to render; `None` once all are handed out or the queue stopped. Waits
    /// while the next tile is too far ahead.
    pub(super) fn claim(&self) -> Option<usize> {
        let mut s = self.lock();
        loop {
            if s.stopped || s.next >= self.total {
                return None;
            }
            if s.next < s.limit {
                s.next += 1;
                return Some(s.next - 1);
            }
            s = self.wait(s);
        }
    }

    pub(super) fn finish(&self, i: usize, tile: Tile) {
        self.lock().finished.insert(i, tile);
        self.changed.notify_all();
    }

    /// Tiles `first .. first + count` once all are finished (letting the threads run further
    /// ahead), or a tile for the caller to render meanwhile; waits if there is none.
    pub(super) fn next_row(&self, first: usize, count: usize) -> Next {
        let end = (first + count).min(self.total);
        let mut s = self.lock();
        loop {
            if s.stopped {
                return Next::Stopped;
            }
            if (first..end).all(|i| s.finished.contains_key(&i)) {
                let row = (first..end)
                    .map(|i| s.finished.remove(&i).expect("finished"))
                    .collect();
                s.limit = (end + self.ahead).min(self.total);
                drop(s);
                self.changed.notify_all();
                return Next::Row(row);
            }
            if s.next < s.limit {
                s.next += 1;
                return Next::Claimed(s.next - 1);
            }
            // Every tile of the row is handed out: another thread is finishing it.
            s = self.wait(s);
        }
    }

    /// Hands out no more tiles.
    pub(super) fn stop(&self) {
        self.lock().stopped = true;
        self.changed.notify_all();
    }
}

/// What the tiles and rows of a render of `rows` rows of `width` pixels on `threads` threads
/// with `materials` materials and `aov_components` AOV values a pixel hold at once: the
/// finished tiles waiting for their row (at most the rows of tiles the threads may run ahead,
/// plus the row being assembled; 12 bytes per pixel, 4 per AOV value, and each tile's
/// counters), the row handed to the sink and the encoder's block of 16 rows (as many bytes
/// per pixel each, EXR).
pub fn held_bytes(
    width: u32,
    rows: u32,
    threads: usize,
    materials: usize,
    aov_components: usize,
) -> u64 {
    let tile = TILE as u64;
    let tiles_per_row = (width as u64).div_ceil(tile);
    let tile_rows = (rows as u64).div_ceil(tile);
    let held_tiles = ((AHEAD_ROWS as u64 + 1) * tiles_per_row
        + AHEAD_TILES_PER_THREAD as u64 * threads as u64)
        .min(tiles_per_row * tile_rows);
    let nmat = materials as u64;
    let per_pixel = 12 + 4 * aov_components as u64;
    let rows_held = width as u64 * per_pixel * (1 + 16);
    held_tiles * (tile * tile * per_pixel + nmat * 16 + 128) + rows_held
}

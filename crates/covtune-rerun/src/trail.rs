//! The driven path: pieces logged as growing strips (see the crate docs), or static groups.

use std::sync::PoisonError;

use covtune_core::trace::{PlantSample, TickRecord};
use rerun::{Image, LineStrips2D, TimeColumn};

use crate::style::{SWATH, SWATH_DRAW_ORDER, SWATH_IMAGE, TRAIL, TRAIL_RADIUS_POINTS};
use crate::{
    BatchState, MapHistory, RecordError, Recorder, TIMELINE, TRAIL_EMIT_EVERY, TRAIL_GROUP_PIECES,
    TRAIL_MIN_STEP_M, TRAIL_PIECE_VERTICES, TRAIL_TOLERANCE_M, log_error, simplify,
};

/// The trail piece being built.
#[derive(Debug, Default)]
pub(crate) struct Trail {
    /// Index of the current piece (its entity is `world/trail/{piece:04}`).
    piece: usize,
    /// Vertices of the current piece \[m\].
    vertices: Vec<[f32; 2]>,
    /// Vertices added since the current piece was last logged.
    unsent: usize,
    /// Time of the newest vertex \[s\].
    last_t_s: f64,
    /// The newest vertex, full precision \[m\].
    last: Option<[f64; 2]>,
}

/// One logged state of one trail piece.
pub(crate) struct TrailRow {
    piece: usize,
    t_s: f64,
    strip: Vec<[f32; 2]>,
}

impl Trail {
    /// Adds a true position \[m\] at `t_s` \[s\]; pushes onto `out` the piece states that became due.
    /// Whether the position became a vertex (it is not closer than [`TRAIL_MIN_STEP_M`] to the
    /// last one).
    fn push(&mut self, t_s: f64, x: f64, y: f64, out: &mut Vec<TrailRow>) -> bool {
        if let Some([lx, ly]) = self.last
            && (x - lx).hypot(y - ly) < TRAIL_MIN_STEP_M
        {
            return false;
        }
        self.last = Some([x, y]);
        self.last_t_s = t_s;
        self.vertices.push([x as f32, y as f32]);
        self.unsent += 1;
        if self.vertices.len() >= TRAIL_PIECE_VERTICES {
            self.emit(out);
            // The next piece starts where this one ends, so the trail has no gaps.
            let last = self.vertices[self.vertices.len() - 1];
            self.piece += 1;
            self.vertices = vec![last];
        } else if self.unsent >= TRAIL_EMIT_EVERY {
            self.emit(out);
        }
        true
    }

    /// Logs the current piece if it has vertices not yet logged.
    fn emit(&mut self, out: &mut Vec<TrailRow>) {
        if self.unsent == 0 || self.vertices.len() < 2 {
            return;
        }
        self.unsent = 0;
        out.push(TrailRow {
            piece: self.piece,
            t_s: self.last_t_s,
            strip: self.vertices.clone(),
        });
    }
}

impl Recorder {
    /// Extends the trail with the true positions of this batch: the plant samples when there
    /// are any (they are finer), the ticks' true poses otherwise.
    pub(crate) fn log_trail(
        &self,
        ticks: &[TickRecord],
        plant: &[PlantSample],
    ) -> Result<(), RecordError> {
        // Held while logging too, so batches from two threads cannot interleave pieces.
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        let mut rows = Vec::new();
        let positions: Box<dyn Iterator<Item = (f64, f64, f64)>> = if plant.is_empty() {
            Box::new(ticks.iter().map(|t| {
                let p = t.world_from_robot_true;
                (t.t_s, p.x, p.y)
            }))
        } else {
            Box::new(plant.iter().map(|s| {
                let p = s.world_from_robot;
                (s.t_s, p.x, p.y)
            }))
        };
        let state = &mut *state;
        for (t_s, x, y) in positions {
            if state.trail.push(t_s, x, y, &mut rows)
                && let Some(raster) = &mut state.swath_raster
            {
                raster.stamp(t_s, x, y);
            }
        }
        // A live view should show the trail up to the end of the batch.
        state.trail.emit(&mut rows);
        if let Some(raster) = &mut state.swath_raster
            && raster.take_changed()
        {
            let [r, g, b, a] = SWATH.0.to_array();
            let [cols, rows] = raster.size().map(|n| n as u32);
            self.static_(
                SWATH_IMAGE,
                &Image::from_rgba32(raster.rgba([r, g, b], a), [cols, rows])
                    .with_draw_order(SWATH_DRAW_ORDER),
            )?;
        }
        if self.history == MapHistory::Latest {
            return self.log_trail_groups(state, rows);
        }

        for piece_rows in rows.chunk_by(|a, b| a.piece == b.piece) {
            let piece = piece_rows[0].piece;
            let path = format!("world/trail/{piece:04}");
            // The swath: the same strips, as wide as the tool, translucent, under the rest.
            let swath = state
                .swath_radius
                .map(|r| (format!("world/swath/{piece:04}"), r));
            if piece >= state.trail_pieces_styled {
                // Sent straight out like the strips below (a static `log` would wait in the
                // stream's batcher, and a long batch's strips would reach a file or a viewer
                // before their styles, drawn in fallback colours until the styles came).
                self.static_columns(
                    &path,
                    LineStrips2D::update_fields()
                        .with_colors([self.run.as_ref().map_or(TRAIL, |r| r.1)])
                        .with_radii([TRAIL_RADIUS_POINTS])
                        .columns_of_unit_batches(),
                )?;
                if let Some((swath_path, radius)) = &swath {
                    self.static_columns(
                        swath_path,
                        LineStrips2D::update_fields()
                            .with_colors([SWATH])
                            .with_radii([*radius])
                            .with_draw_order(SWATH_DRAW_ORDER)
                            .columns_of_unit_batches(),
                    )?;
                }
                state.trail_pieces_styled = piece + 1;
            }
            let times =
                || TimeColumn::new_duration_secs(TIMELINE, piece_rows.iter().map(|r| r.t_s));
            // Serialised once, sent to the swath and the trail.
            let strips: Vec<rerun::SerializedComponentColumn> =
                LineStrips2D::new(piece_rows.iter().map(|r| r.strip.clone()))
                    .columns_of_unit_batches()
                    .map_err(|e| log_error(&path, e.into()))?
                    .collect();
            if let Some((swath_path, _)) = &swath {
                self.columns(swath_path, times(), Ok(strips.clone()))?;
            }
            self.columns(&path, times(), Ok(strips))?;
        }
        Ok(())
    }

    /// The trail without history ([`MapHistory::Latest`]): each group of
    /// [`TRAIL_GROUP_PIECES`] pieces that `rows` touch, as it is after them, static.
    pub(crate) fn log_trail_groups(
        &self,
        state: &mut BatchState,
        rows: Vec<TrailRow>,
    ) -> Result<(), RecordError> {
        let colour = self.run.as_ref().map_or(TRAIL, |r| r.1);
        let mut rows = rows.into_iter().peekable();
        while let Some(row) = rows.next() {
            let group = row.piece / TRAIL_GROUP_PIECES;
            if group != state.trail_group_index {
                // The previous group is complete: it went out as it ended.
                state.trail_group.clear();
                state.trail_group_index = group;
            }
            let k = row.piece % TRAIL_GROUP_PIECES;
            if state.trail_group.len() <= k {
                state.trail_group.resize(k + 1, Vec::new());
            }
            state.trail_group[k] = simplify(&row.strip, TRAIL_TOLERANCE_M);
            // Sent once the group's last row of this batch is in.
            if rows
                .peek()
                .is_none_or(|next| next.piece / TRAIL_GROUP_PIECES != group)
            {
                self.static_(
                    &format!("world/trail/{group:04}"),
                    &LineStrips2D::new(state.trail_group.iter().cloned())
                        .with_colors([colour])
                        .with_radii([TRAIL_RADIUS_POINTS]),
                )?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trail_is_linear_in_run_length() {
        let mut trail = Trail::default();
        let mut rows = Vec::new();
        let n = 10_000;
        for i in 0..n {
            trail.push(
                i as f64 * 0.05,
                i as f64 * TRAIL_MIN_STEP_M * 1.5,
                0.0,
                &mut rows,
            );
        }
        trail.emit(&mut rows);
        let vertices: usize = rows.iter().map(|r| r.strip.len()).sum();
        // About n * (K + N) / (2 N) for pieces of K vertices logged every N; allow twice that.
        // One growing strip would log about n^2 / (2 N) = 10^7 vertices here.
        let bound = n * (TRAIL_PIECE_VERTICES + TRAIL_EMIT_EVERY) / TRAIL_EMIT_EVERY;
        assert!(vertices <= bound, "{vertices} > {bound}");
        // Pieces are joined: each starts at the previous piece's last vertex.
        let finals: Vec<&TrailRow> = rows
            .windows(2)
            .filter(|w| w[0].piece != w[1].piece)
            .map(|w| &w[0])
            .collect();
        for f in finals {
            let next = rows.iter().find(|r| r.piece == f.piece + 1).unwrap();
            assert_eq!(next.strip[0], *f.strip.last().unwrap());
        }
        // The last logged state ends at the last vertex.
        assert_eq!(
            rows.last().unwrap().strip.last().unwrap()[0],
            ((n - 1) as f64 * TRAIL_MIN_STEP_M * 1.5) as f32
        );
    }

    #[test]
    fn trail_skips_samples_closer_than_the_minimum_step() {
        let mut trail = Trail::default();
        let mut rows = Vec::new();
        for i in 0..100 {
            trail.push(i as f64, i as f64 * 0.001, 0.0, &mut rows);
        }
        trail.emit(&mut rows);
        // 0.099 m in 0.001 m steps: a vertex every 0.02 m.
        assert_eq!(rows.last().unwrap().strip.len(), 5);
    }
}

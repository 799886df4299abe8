//! Reachability over enterable cells (`SPEC §2`: starts and destinations
//! must be mutually reachable), with the 8 Moore moves of `SPEC §1`.

use crate::geometry::{Cell, Move};
use crate::terrain::TerrainView;
use std::collections::VecDeque;

/// Every cell reachable from `start` by Moore moves over enterable cells,
/// as a row-major mask. Empty (all false) if `start` is not enterable.
pub fn reachable_from(view: TerrainView<'_>, start: Cell) -> Vec<bool> {
    let mut seen = vec![false; view.width() as usize * view.height() as usize];
    let Some(i0) = view.index(start).filter(|_| view.is_enterable(start)) else {
        return seen;
    };
    seen[i0] = true;
    let mut queue = VecDeque::from([start]);
    while let Some(c) = queue.pop_front() {
        for m in Move::ALL {
            let n = c.step(m);
            if let Some(i) = view.index(n)
                && !seen[i]
                && view.is_enterable(n)
            {
                seen[i] = true;
                queue.push_back(n);
            }
        }
    }
    seen
}

/// Length in moves of the shortest 8-connected path from `from` to `to`
/// over enterable cells, or `None` when there is none. (The yardstick for
/// agent path lengths.)
pub fn shortest_path_len(view: TerrainView<'_>, from: Cell, to: Cell) -> Option<u32> {
    let n = view.width() as usize * view.height() as usize;
    let (i0, it) = (view.index(from)?, view.index(to)?);
    if !view.is_enterable(from) || !view.is_enterable(to) {
        return None;
    }
    let mut dist = vec![u32::MAX; n];
    dist[i0] = 0;
    let mut queue = VecDeque::from([from]);
    while let Some(c) = queue.pop_front() {
        let d = dist[view.index(c)?];
        if view.index(c) == Some(it) {
            return Some(d);
        }
        for m in Move::ALL {
            let nb = c.step(m);
            if let Some(i) = view.index(nb)
                && dist[i] == u32::MAX
                && view.is_enterable(nb)
            {
                dist[i] = d + 1;
                queue.push_back(nb);
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Terrain;

    /// 5 x 3 with a no-go wall at x = 2 except a gap at the top (y = 2).
    fn walled(gap: bool) -> Terrain {
        let mut regions = vec![0u8; 15];
        for y in 0..3 {
            if !(gap && y == 2) {
                regions[y * 5 + 2] = 8;
            }
        }
        Terrain::from_layers(5, 3, vec![0.5; 15], regions, vec![0; 15]).unwrap()
    }

    #[test]
    fn a_wall_cuts_and_a_gap_joins() {
        let t = walled(false);
        let m = reachable_from(t.view(), Cell::new(0, 0));
        assert!(m[0] && !m[4]);
        assert_eq!(
            shortest_path_len(t.view(), Cell::new(0, 0), Cell::new(4, 0)),
            None
        );
        let t = walled(true);
        assert!(reachable_from(t.view(), Cell::new(0, 0))[4]);
        // (0,0) -> (1,1) -> (2,2) -> (3,1) -> (4,0): four diagonal moves.
        assert_eq!(
            shortest_path_len(t.view(), Cell::new(0, 0), Cell::new(4, 0)),
            Some(4)
        );
    }

    #[test]
    fn diagonal_moves_cut_corners() {
        // Obstacles at (1,0) and (0,1) do not stop (0,0) -> (1,1).
        let t = Terrain::from_layers(2, 2, vec![0.5; 4], vec![0; 4], vec![0, 1, 2, 0]).unwrap();
        assert_eq!(
            shortest_path_len(t.view(), Cell::new(0, 0), Cell::new(1, 1)),
            Some(1)
        );
    }
}

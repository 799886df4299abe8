//! Whatever bytes an agent process sends as its move, the supervisor's
//! side of the wire cannot panic (nothing an agent sends can crash the
//! supervisor): reading the answer, reading the state delta,
//! applying it to the supervisor's copy of the agent's state and encoding
//! that state for a restart either work or return an error.

use peg_agent::AgentState;
use peg_protocol::shm::{self, MoveMsg};
use peg_protocol::wire;
use peg_world::Cell;
use proptest::prelude::*;

fn msg(bytes: &[u8]) -> MoveMsg {
    assert_eq!(bytes.len(), std::mem::size_of::<MoveMsg>());
    // SAFETY: MoveMsg is a `repr(C)` struct of integers and floats, for
    // which every bit pattern is a value; the read is unaligned-safe.
    unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<MoveMsg>()) }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn any_move_message_is_read_applied_and_encoded_without_panic(
        bytes in proptest::collection::vec(any::<u8>(), std::mem::size_of::<MoveMsg>()),
        keep_protocol in any::<bool>(),
        x in -5i32..400, y in -5i32..400,
    ) {
        let mut m = msg(&bytes);
        if keep_protocol {
            m.protocol = shm::PROTOCOL;
        }
        let _ = wire::answer(&m);
        let mut state = AgentState::default();
        for _ in 0..3 {
            if let Ok(d) = wire::delta(&m, Cell::new(x, y)) {
                state.apply(&d);
            }
        }
        let _ = state.encode("identity", "evader");
    }

    #[test]
    fn extreme_wetting_centres_do_not_overflow(
        cx in prop_oneof![Just(i32::MAX), Just(i32::MIN), any::<i32>()],
        cy in prop_oneof![Just(i32::MAX), Just(i32::MIN), any::<i32>()],
    ) {
        let m = MoveMsg {
            protocol: shm::PROTOCOL,
            kind: shm::move_kind::MOVE,
            delta_flags: shm::delta_flag::MARK | shm::delta_flag::MARK_DEST,
            mark_x: cx,
            mark_y: cy,
            ..MoveMsg::default()
        };
        let mut state = AgentState::default();
        if let Ok(d) = wire::delta(&m, Cell::new(1, 1)) {
            state.apply(&d);
        }
    }
}

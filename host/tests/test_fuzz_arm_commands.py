"""Property: any move command either goes out whole (both frames, decoding to what was asked) or raises
WorkspaceError with nothing sent; a stop goes out whatever came before."""
import can
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fusegrasp.config import default_config
from fusegrasp.links.arm import ArmLink, WorkspaceError
from fusegrasp.links.arm.codec import CMD_EXEC, CMD_ORIENT, CMD_TARGET, GRIP_CMD, GRIP_STOP, MODE_STOP, load_dbc

value = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10), st.none(), st.text(max_size=3),
                  st.floats(-1.0, 1.0))
position = st.one_of(st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(0.0, 1.0)),
                     st.lists(value, max_size=4), value)


@pytest.fixture(scope="module")
def link():
    cfg = default_config().replace(workspace={"max_speed_m_s": 1.0, "max_accel_m_s2": 10.0})   # beyond the DBC
    spy = can.Bus(interface="virtual", channel="fuzz-arm")
    arm = ArmLink(can.Bus(interface="virtual", channel="fuzz-arm"), workspace=cfg.workspace)
    yield arm, spy
    arm.close()
    spy.shutdown()


def _sent(spy) -> list:
    out = []
    while (m := spy.recv(0)) is not None:
        out.append(m)
    return out


@given(xyz=position, speed=value, accel=value)
def test_fuzz_a_move_goes_out_whole_or_not_at_all(link, xyz, speed, accel):
    arm, spy = link
    try:
        s = arm.send_move(xyz, speed_m_s=speed, accel_m_s2=accel)
    except WorkspaceError:
        assert _sent(spy) == []
    else:
        frames = _sent(spy)
        assert [m.arbitration_id for m in frames] == [CMD_TARGET, CMD_ORIENT, CMD_EXEC]
        t, o, e = (load_dbc().decode_message(m.arbitration_id, bytes(m.data)) for m in frames)
        assert t["CMD_SEQ"] == o["CMD_SEQ"] == e["CMD_SEQ"] == s
        assert abs(t["X"] - xyz[0]) < 1e-6 and abs(e["Z"] - xyz[2]) < 1e-6 and abs(e["SPEED"] - speed) < 1e-5
    arm.stop()
    a, g = _sent(spy)
    assert (a.arbitration_id, g.arbitration_id) == (CMD_TARGET, GRIP_CMD)
    assert load_dbc().decode_message(CMD_TARGET, bytes(a.data), decode_choices=False)["MODE"] == MODE_STOP
    assert load_dbc().decode_message(GRIP_CMD, bytes(g.data), decode_choices=False)["MODE"] == GRIP_STOP

"""sim.grasp_protocol.parse_protocol: a command line's grasp protocol, its overrides named by field."""

import pytest

from sim.grasp_protocol import parse_protocol


def test_protocol_overrides_name_the_field():
    proto = parse_protocol("reference:push_load=0,stop_failed=true,release=drop")
    assert proto.push_load == 0.0 and proto.stop_failed and proto.release == "drop"
    with pytest.raises(ValueError, match="push_lod=0"):
        parse_protocol("reference:push_lod=0")
    with pytest.raises(ValueError, match="protocol must be"):
        parse_protocol("fastest")


def test_an_optional_integer_field_reads_an_integer():
    proto = parse_protocol("default:noslip_iterations=3,impratio=1")
    assert proto.noslip_iterations == 3 and isinstance(proto.noslip_iterations, int) and proto.impratio == 1.0
    with pytest.raises(ValueError, match="noslip_iterations"):
        parse_protocol("default:noslip_iterations=many")


def test_none_gives_an_optional_field_back_to_the_scene():
    proto = parse_protocol("default:timestep=none,hold_stiffness=None,hold_damping=none")
    assert (proto.timestep, proto.hold_stiffness, proto.hold_damping) == (None, None, None)
    assert parse_protocol("default").timestep == 0.001
    with pytest.raises(ValueError, match="push_load"):  # a field that is never None takes no none
        parse_protocol("default:push_load=none")


def test_an_object_with_a_step_divisor_runs_finer_at_every_step():
    from sim.grasp_protocol import DEFAULT_PROTOCOL, FORMER_PROTOCOL, REFERENCE_PROTOCOL

    # the spray bottle converges only at a quarter of the others' step (docs/sim.md)
    for proto in (DEFAULT_PROTOCOL, REFERENCE_PROTOCOL):
        assert proto.step_on(0.002, "spray_bottle") == 0.00025 and proto.step_on(0.002, "hammer") == 0.001
    assert FORMER_PROTOCOL.step_on(0.002, "spray_bottle") == 0.002  # the former test ran every scene at its own
    finer = parse_protocol("default:timestep=0.00025")  # "4x finer" is 4x finer for the bottle too
    assert finer.step_on(0.002, "spray_bottle") == 0.0000625 and finer.step_on(0.002, "plate") == 0.00025
    own = parse_protocol("default:timestep=none")
    assert own.step_on(0.002, "spray_bottle") == 0.0005 and own.step_on(0.002) == 0.002
    assert parse_protocol("default:step_divisors=none").step_on(0.002, "spray_bottle") == 0.001
    assert parse_protocol("default:step_divisors=").step_divisors == ()
    assert parse_protocol("default:step_divisors=plate:2;spoon:3").step_divisors == (("plate", 2), ("spoon", 3))


@pytest.mark.parametrize("text, message", [
    ("default:step_divisors=plate", "each item must be OBJECT:DIVISOR \\(an integer\\), got 'plate'"),
    ("default:step_divisors=plate:x", "each item must be OBJECT:DIVISOR"),
    ("default:step_divisors=plate:0", "each item must be \\(object name, integer >= 1\\), got \\('plate', 0\\)"),
    ("default:step_divisors=plate:2;plate:3", "an object is named twice"),
])
def test_bad_step_divisors_are_refused_with_the_item(text, message):
    with pytest.raises(ValueError, match=message):
        parse_protocol(text)


def test_step_divisors_must_be_pairs():
    from sim.grasp_protocol import GraspProtocol

    for bad in ([("plate", 2)], (("plate", 2.0),), (("", 2),), (("plate", True),), (("plate",),)):
        with pytest.raises(ValueError, match="step_divisors"):
            GraspProtocol(step_divisors=bad)


@pytest.mark.parametrize("text, message", [
    ("default:close_strength=1.5", "close_strength must be a fraction of the force limits in \\(0, 1\\], got 1.5"),
    ("default:close_strength=0", "close_strength must be finite and positive, got 0.0"),
    ("default:touch_check_time=0", "touch_check_time must be finite and positive"),
    ("default:touch_response=hold", "touch_response must be one of \\['yield', 'stop'\\], got 'hold'"),
    ("default:close_strength=0.05,grip_time=0,close_strength=0.1", "gives the field close_strength twice"),
    ("default:grip_hold=arm", "grip_hold must be one of \\['spring', 'damper'\\], got 'arm'"),
    ("default:grip_hold=damper,release=drop", "grip_hold='damper' needs a grip phase .* release='drop'"),
    ("default:grip_hold=damper,human_grip=false", "grip_hold='damper' needs a grip phase .*human_grip=False"),
    ("default:reference=grip", "reference must be one of \\['placement', 'release', 'settle'\\]"),
    ("default:grip_control=closed", "grip_control must be one of \\['set', 'follow'\\], got 'closed'"),
    ("default:grip_control=follow,human_grip=false", "grip_control='follow' needs a grip phase \\(human_grip\\)"),
    ("default:grip_band=1", "grip_band must be a fraction of the grip's target in \\(0, 1\\), got 1.0"),
    ("default:grip_band=0", "grip_band must be finite and positive"),
    ("default:grip_check_time=-0.01", "grip_check_time must be finite and positive"),
])
def test_the_close_and_the_reference_refuse_what_they_cannot_mean(text, message):
    with pytest.raises(ValueError, match=message):
        parse_protocol(text)
    assert parse_protocol("default:close_strength=1").close_strength == 1.0  # the edge is allowed


def test_a_protocol_comes_back_from_its_record_after_a_json_round_trip():
    import dataclasses
    import json

    from sim.grasp_protocol import PROTOCOLS, GraspProtocol

    for protocol in PROTOCOLS.values():
        record = json.loads(json.dumps(dataclasses.asdict(protocol)))
        assert GraspProtocol.from_dict(record) == protocol
    # a record of before the field ran every object at its one step
    record = dataclasses.asdict(PROTOCOLS["default"])
    del record["step_divisors"]
    assert GraspProtocol.from_dict(record).step_divisors == ()

"""analysis.study.drum_state: the drum run's state survives a checkpoint's JSON round trip."""
import json

from analysis.study.drum_state import DrumState


def test_round_trip_through_json():
    s = DrumState(phase="measure", phase_t0=2.5, rows=[{"time": 2.6, "phase": "measure", "angle_deg": 51.0}],
                  flags=["x"], t_settled=1.0, t_steady=2.5, steady=True, checkpoint_cost_s=3.0,
                  rolling_stats={"measure": {"particles": 10}})
    s.wall_split["engines_s"] = 12.0
    back = DrumState.from_payload(json.loads(json.dumps({"identity": {}, "iter": 100, **s.payload()})), 100)
    assert back == s


def test_a_payload_from_before_the_wall_split_starts_it_at_its_iteration():
    """Checkpoints written before the split was recorded: the run's split covers it from the checkpoint on."""
    old = {"phase": "spinup", "phase_t0": 1.2, "rows": [], "flags": [], "failure": None, "t_settled": 1.2,
           "t_steady": None, "steady": False, "resumed": [], "scene": "checkpoint-40.yade.bin.gz"}
    s = DrumState.from_payload(old, 40)
    assert s.phase == "spinup" and s.wall_split_from_iter == 40 and s.wall_split["engines_s"] == 0.0
    assert DrumState.from_payload({**old, "wall_split": {"engines_s": 5.0}}, 40).wall_split == \
        {"build_s": 0.0, "engines_s": 5.0, "sampling_s": 0.0}

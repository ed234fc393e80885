"""Golden outputs of the deterministic policy: record them once, replay them in test_policy_golden.py.

Recorded (``--write``) from seeded in-process episodes (evaluation/episode.py, template detection,
leg classifier ``adaptive``, the tracked rule of config/policy.yaml) for every policy preset x both
scenarios x a few worlds and seeds: every call the episode made on the policy (``reset``,
``set_map`` with the grid itself, ``decide`` with all its inputs, ``observe``) with the policy's
answers (the whole :meth:`Decision.to_dict` as a SHA-256 of its canonical JSON plus its main fields
in clear, and the reward terms), the episode's result, and the config the policy was built with.

Replay (:func:`replay_case`) rebuilds the policy from the recorded configs and feeds it the recorded
inputs, so it checks the policy code alone: it does not depend on the simulator, the perception, the
navigation or config/*.yaml. The end-to-end goldens (``EPISODES_E2E``, ``CAMPAIGN_ARGS``) run the whole
pipeline again and compare the results; they depend on everything else too.

    .venv/bin/python test/unit/policy_golden.py --write   # after an intended behaviour change only
"""
from __future__ import annotations

import argparse
import base64
import gzip
import hashlib
import json
import os
import sys
import tempfile
import zlib
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
GOLDEN_PATH = os.path.join(HERE, "data", "policy_golden.json.gz")

PRESETS = ("thesis_examples", "table_5_23", "social", "social_saturating", "social_confirm",
           "social_confirm_view", "social_confirm_auto")
SCENARIOS = ("DANGER", "DISCOVER")
# world -> (seeds, max_actions, max_time s, stop_rule or None = a fixed budget like the airport suite)
WORLDS = {
    "lab_group_vs_single": ((0, 1), 8, 240.0, "tracked"),
    "lab_occlusion_target": ((0,), 8, 240.0, "tracked"),
    "lab_queue": ((1,), 8, 240.0, "tracked"),
    "crowded_people_only": ((0,), 8, 240.0, "tracked"),
    "airport_terminal": ((0,), 10_000, 25.0, None),
}
# (world, seed, presets) whose episodes keep every input for the replay test (the others keep the outputs)
REPLAY = (("lab_group_vs_single", 0, PRESETS),
          ("crowded_people_only", 0, ("social", "social_confirm", "social_confirm_view", "social_confirm_auto")),
          ("airport_terminal", 0, ("social", "social_confirm_auto")),
          ("lab_occlusion_target", 0, ("social_confirm", "social_confirm_view")))
EPISODES_E2E = (("crowded_people_only", "DISCOVER", "social_confirm_auto", 0),)
"""Cases whose whole episode the unit test runs again (a few seconds each); ``--check-e2e`` runs all."""
CAMPAIGN_TEST_WORLD = "lab_queue"
"""The unit test runs the golden campaign in this world only (4 of its 8 runs); ``--check-e2e`` runs all."""
CAMPAIGN_ARGS = ["--suite", "lab", "--worlds", "lab_queue", "lab_group_vs_single", "--seeds", "1",
                 "--first-seed", "1", "--max-actions", "3", "--lab-stop-rules", "tracked",
                 "--policy-preset", "social_confirm_auto", "--compare-presets", "social", "--results-md", ""]
"""A small ``run_experiments`` campaign (8 short runs) whose results.jsonl is golden (minus ``wall_time``)."""
VOLATILE = ("wall_time",)


def cases() -> List[Dict[str, Any]]:
    out = []
    for world, (seeds, max_actions, max_time, stop_rule) in WORLDS.items():
        for preset in PRESETS:
            for scenario in SCENARIOS:
                for seed in seeds:
                    out.append({"world": world, "scenario": scenario, "preset": preset, "seed": seed,
                                "max_actions": max_actions, "max_time": max_time, "stop_rule": stop_rule})
    return out


def keeps_inputs(c: Dict[str, Any]) -> bool:
    return any(c["world"] == w and c["seed"] == s and c["preset"] in ps for w, s, ps in REPLAY)


def case_id(c: Dict[str, Any]) -> str:
    return "%s/%s/%s/%d" % (c["world"], c["scenario"], c["preset"], c["seed"])


# ---------------------------------------------------------------------------- (de)serialisation
def enc(a) -> Any:
    """Exact JSON form of an optional float array (json keeps float64 exactly; nan/inf as NaN/Infinity)."""
    if a is None:
        return None
    a = np.asarray(a, dtype=float)
    return {"shape": list(a.shape), "v": a.reshape(-1).tolist()}


def dec(d) -> Optional[np.ndarray]:
    if d is None:
        return None
    return np.asarray(d["v"], dtype=float).reshape(d["shape"])


def enc_view(view) -> Any:
    if view is None:
        return None
    return {"pose": enc(view.pose), "angles": enc(view.angles), "ranges": enc(view.ranges)}


def dec_view(d):
    from social_active_perception.perception.window import LaserView

    return None if d is None else LaserView(dec(d["pose"]), dec(d["angles"]), dec(d["ranges"]))


def enc_grid(grid) -> Any:
    if grid is None:
        return None
    data = np.ascontiguousarray(grid.data, dtype=np.int8)
    return {"shape": list(data.shape), "resolution": float(grid.resolution), "origin": list(grid.origin),
            "data": base64.b64encode(zlib.compress(data.tobytes(), 9)).decode("ascii")}


def dec_grid(d):
    from social_active_perception.navigation.grid import OccupancyGrid

    if d is None:
        return None
    data = np.frombuffer(zlib.decompress(base64.b64decode(d["data"])), dtype=np.int8).reshape(d["shape"])
    return OccupancyGrid(data.copy(), d["resolution"], tuple(d["origin"]))


def canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


def sha256(obj: Any) -> str:
    return hashlib.sha256(canonical(obj).encode("utf-8")).hexdigest()


def decision_out(d) -> Dict[str, Any]:
    """What is compared of a Decision: the SHA-256 of its whole to_dict, and its main fields in clear."""
    full = d.to_dict()
    return {"sha256": sha256(full),
            "action": full["action"], "thesis_action": full["thesis_action"], "target_kind": full["target_kind"],
            "target_cluster": full["target_cluster"], "target_ids": full["target_ids"], "goal": full["goal"],
            "fallback": full["fallback"], "weighted": full["weighted"]}


class RecordingPolicy:
    """Wraps a DeterministicPolicy and logs every call the episode runner makes on it."""

    def __init__(self, policy) -> None:
        self.policy = policy
        self.calls: List[Dict[str, Any]] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.policy, name)

    def reset(self) -> None:
        self.calls.append({"op": "reset"})
        self.policy.reset()

    def set_map(self, grid) -> None:
        self.calls.append({"op": "set_map", "grid": enc_grid(grid)})
        self.policy.set_map(grid)

    def decide(self, robot_pose, likely_points, undefined_points, detections=None, confidences=None, time=None,
               footprint=None, outline_radius=None, view=None, moving=None):
        args = {"robot_pose": enc(robot_pose), "likely": enc(likely_points), "undefined": enc(undefined_points),
                "detections": enc(detections), "confidences": enc(confidences), "time": time,
                "footprint": enc(footprint), "outline_radius": enc(outline_radius), "view": enc_view(view)}
        if moving is not None and np.asarray(moving, dtype=bool).any():  # recorded before the flag: only when set
            args["moving"] = enc(np.asarray(moving, dtype=float))
        d = self.policy.decide(robot_pose, likely_points, undefined_points, detections, confidences, time,
                               footprint=footprint, outline_radius=outline_radius, view=view, moving=moving)
        self.calls.append({"op": "decide", "args": args, "args_sha256": sha256(args), "out": decision_out(d)})
        return d

    def observe(self, detections, succeeded: bool = True):
        t = self.policy.observe(detections, succeeded=succeeded)
        args = {"detections": enc(detections), "succeeded": bool(succeeded)}
        self.calls.append({"op": "observe", "args": args, "args_sha256": sha256(args), "out": t.to_dict()})
        return t


# ---------------------------------------------------------------------------- episodes
def build_policy(case: Dict[str, Any], policy_config: Optional[Dict[str, Any]] = None,
                 confirmation: Optional[Dict[str, Any]] = None):
    """The policy of ``case``: from config/policy.yaml (recording) or from the recorded config dicts (replay)."""
    from social_active_perception.policy import DeterministicPolicy, PolicyConfig, load_policy_config
    from social_active_perception.policy.confirmation import ConfirmationConfig, load_confirmation_config

    if policy_config is None:
        cfg = load_policy_config(overrides={"preset": case["preset"], "scenario": case["scenario"],
                                            "seed": case["seed"]})
    else:
        cfg = PolicyConfig(**policy_config)
    conf = (load_confirmation_config(overrides={"rule": "tracked"}) if confirmation is None
            else ConfirmationConfig(**confirmation))
    return DeterministicPolicy(case["scenario"], cfg, confirmation=conf)


def episode_config(case: Dict[str, Any], confirmation: Optional[Dict[str, Any]] = None):
    from social_active_perception.evaluation.episode import EpisodeConfig
    from social_active_perception.policy.confirmation import ConfirmationConfig, load_confirmation_config

    conf = (load_confirmation_config(overrides={"rule": "tracked"}) if confirmation is None
            else ConfirmationConfig(**confirmation))
    lab = case["stop_rule"] is not None
    return EpisodeConfig(world=case["world"], scenario=case["scenario"], seed=case["seed"],
                         max_actions=case["max_actions"], max_time=case["max_time"], stop_when_all_found=lab,
                         confirmation=conf, stop_rule=case["stop_rule"] or "any")


def run_case(case: Dict[str, Any], keep_inputs: bool = False, confirmation: Optional[Dict[str, Any]] = None
             ) -> Dict[str, Any]:
    """Run ``case`` end to end with a recording policy -> the golden record of it (with the policy's
    inputs when ``keep_inputs``, else only their SHA-256). ``confirmation``: the tracked rule's config dict
    (None: config/policy.yaml, when recording; a golden's own when re-running it, so that a later change of
    the shipped rule's defaults does not count as a change of the policy code)."""
    from social_active_perception.evaluation.episode import (
        DeterministicAdapter,
        PerceptionPipeline,
        run_episode,
    )

    policy = build_policy(case, confirmation=confirmation)
    rec = RecordingPolicy(policy)
    adapter = DeterministicAdapter(rec, name="deterministic@" + case["preset"])
    result = run_episode(episode_config(case, confirmation), PerceptionPipeline.from_config("leg_pairs", overrides={"classifier": "adaptive"}), adapter,
                         record_steps=True)
    out = {k: v for k, v in result.to_dict().items() if k not in VOLATILE}
    calls = json.loads(canonical(rec.calls))
    if not keep_inputs:
        for call in calls:
            call.pop("args", None)
            call.pop("grid", None)
    return {"case": case, "policy_config": policy.config.to_dict(), "confirmation": policy.confirmation.to_dict(),
            "calls": calls, "result": json.loads(canonical(out)), "replay": bool(keep_inputs)}


def compare_episode(golden: Dict[str, Any], got: Dict[str, Any]) -> Tuple[str, List[str]]:
    """A re-run episode against its golden -> (verdict, messages).

    verdict ``same``; ``policy`` when the policy answered differently to the same inputs (or the
    results differ with the same policy answers); ``inputs`` when the policy's inputs differed
    before any answer did (the simulator, perception, navigation or config changed, not the policy).
    """
    gc = [c for c in golden["calls"] if c["op"] in ("decide", "observe")]
    nc = [c for c in got["calls"] if c["op"] in ("decide", "observe")]
    for i, (a, b) in enumerate(zip(gc, nc)):
        if a["op"] != b["op"] or a["args_sha256"] != b["args_sha256"]:
            return "inputs", ["call %d (%s): the policy's inputs differ from the golden's" % (i, a["op"])]
        if canonical(a["out"]) != canonical(b["out"]):
            return "policy", ["call %d (%s): same inputs, got %s, golden %s" % (i, a["op"], b["out"], a["out"])]
    if len(gc) != len(nc):
        return "inputs", ["%d policy calls, golden %d" % (len(nc), len(gc))]
    # fields added to EpisodeResult after the recording (e.g. the collision causes) are not compared
    recorded = {k: got["result"].get(k) for k in golden["result"]}
    if canonical(golden["result"]) != canonical(recorded):
        keys = sorted(k for k in golden["result"] if golden["result"][k] != got["result"].get(k))
        return "policy", ["results differ in %s" % keys]
    return "same", []


def replay_case(record: Dict[str, Any]) -> List[str]:
    """Feed the recorded inputs to a policy built from the recorded configs -> mismatch messages ([] = same)."""
    policy = build_policy(record["case"], record["policy_config"], record["confirmation"])
    problems: List[str] = []
    n_decide = 0
    for call in record["calls"]:
        op = call["op"]
        if op == "reset":
            policy.reset()
        elif op == "set_map":
            policy.set_map(dec_grid(call["grid"]))
        elif op == "decide":
            a = call["args"]
            d = policy.decide(dec(a["robot_pose"]), dec(a["likely"]), dec(a["undefined"]), dec(a["detections"]),
                              dec(a["confidences"]), a["time"], footprint=dec(a["footprint"]),
                              outline_radius=dec(a["outline_radius"]), view=dec_view(a["view"]),
                              moving=dec(a.get("moving")))
            got = json.loads(canonical(decision_out(d)))
            if canonical(got) != canonical(call["out"]):
                diff = sorted(k for k in got if canonical(got[k]) != canonical(call["out"].get(k)))
                problems.append("decision %d differs in %s: got %s, golden %s" % (
                    n_decide, diff, {k: got[k] for k in diff}, {k: call["out"].get(k) for k in diff}))
                return problems  # later calls depend on this one
            n_decide += 1
        elif op == "observe":
            t = policy.observe(dec(call["args"]["detections"]), succeeded=call["args"]["succeeded"])
            if canonical(t.to_dict()) != canonical(call["out"]):
                problems.append("observe after decision %d: got %s, golden %s" % (n_decide, t.to_dict(), call["out"]))
                return problems
    return problems


def confirm_args(confirmation: Optional[Dict[str, Any]]) -> List[str]:
    """``--confirm KEY=VALUE ...`` that make ``run_experiments`` use the tracked rule ``confirmation`` (a config
    dict; None / empty: no arguments, config/policy.yaml as it is)."""
    if not confirmation:
        return []
    return ["--confirm"] + ["%s=%s" % (k, v) for k, v in sorted(confirmation.items()) if k != "rule"]


def run_campaign(extra_args: List[str], out_dir: str, confirmation: Optional[Dict[str, Any]] = None
                 ) -> List[Dict[str, Any]]:
    """``run_experiments CAMPAIGN_ARGS + extra_args --out out_dir`` -> its results.jsonl records (no wall_time);
    ``confirmation``: the tracked rule to run it with (:func:`confirm_args`)."""
    from social_active_perception.evaluation import experiments
    from social_active_perception.io_utils import read_jsonl

    rc = experiments.main(CAMPAIGN_ARGS + list(extra_args) + confirm_args(confirmation) + ["--out", out_dir])
    assert rc == 0
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in read_jsonl(os.path.join(out_dir, "results.jsonl"))]


def load_golden(path: str = GOLDEN_PATH) -> Dict[str, Any]:
    with gzip.open(path, "rt", encoding="utf-8") as f:
        return json.load(f)


def write_golden(path: str = GOLDEN_PATH) -> Dict[str, Any]:
    from tqdm import tqdm

    records = [run_case(c, keeps_inputs(c)) for c in tqdm(cases(), desc="episodes")]
    with tempfile.TemporaryDirectory() as tmp:
        campaign = run_campaign(["--jobs", "1"], tmp)
    golden = {"episodes": records, "campaign": {"args": CAMPAIGN_ARGS, "results": campaign}}
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp_path = path + ".tmp"
    with gzip.open(tmp_path, "wt", encoding="utf-8", compresslevel=9) as f:
        json.dump(golden, f, sort_keys=True, separators=(",", ":"))
    os.replace(tmp_path, path)
    return golden


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write", action="store_true", help="record the goldens into %s" % GOLDEN_PATH)
    ap.add_argument("--check", action="store_true", help="replay the recorded goldens")
    ap.add_argument("--check-e2e", action="store_true", help="run every golden episode and the campaign again")
    args = ap.parse_args(argv)
    if args.write:
        golden = write_golden()
        n = sum(1 for r in golden["episodes"] for c in r["calls"] if c["op"] == "decide")
        print("wrote %s: %d episodes, %d decisions, %d campaign runs (%d bytes)" % (
            GOLDEN_PATH, len(golden["episodes"]), n, len(golden["campaign"]["results"]), os.path.getsize(GOLDEN_PATH)))
    if args.check:
        bad = 0
        for r in load_golden()["episodes"]:
            if not r["replay"]:
                continue
            p = replay_case(r)
            if p:
                bad += 1
                print(case_id(r["case"]), p)
        print("%d replayed episodes differ" % bad)
        if bad:
            return 1
    if args.check_e2e:
        from tqdm import tqdm

        golden = load_golden()
        verdicts: Dict[str, int] = {}
        for r in tqdm(golden["episodes"], desc="episodes"):
            verdict, msg = compare_episode(r, run_case(r["case"]))
            verdicts[verdict] = verdicts.get(verdict, 0) + 1
            if msg:
                print(case_id(r["case"]), verdict, msg)
        with tempfile.TemporaryDirectory() as tmp:
            same = ([canonical(r) for r in run_campaign(["--jobs", "1"], tmp)]
                    == [canonical(r) for r in golden["campaign"]["results"]])
        print("episodes: %s; campaign results.jsonl %s" % (verdicts, "same" if same else "DIFFERENT"))
        return 0 if same and set(verdicts) == {"same"} else 1
    return 0


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(HERE, "..", "..", "src"))
    sys.exit(main())

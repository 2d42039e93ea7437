"""Scenario loading and validation: every bad file stops with one line naming file, key, value."""

import subprocess
import sys
from pathlib import Path

import pytest

from netsim.errors import UsageError
from netsim.scenario import (
    SimConfig,
    StackConfig,
    apply_dotted,
    builtin_scenarios,
    load_scenario,
    with_overrides,
)

REPO = Path(__file__).resolve().parents[2]
MAPS = REPO.parent / "shared" / "maps"


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


def test_every_builtin_loads_or_needs_only_a_map():
    names = builtin_scenarios()
    for must in ("randomized_clutter", "tabletop_19", "lab_hall_40", "real_map", "stress"):
        assert must in names
    assert sum(n.startswith("contacts_") for n in names) >= 4
    for name in names:
        if name == "real_map":
            with pytest.raises(UsageError, match="--map"):
                load_scenario(name)
        else:
            cfg = load_scenario(name)
            assert isinstance(cfg, SimConfig) and cfg.name == name


def test_paper_scenarios_have_the_papers_numbers():
    assert load_scenario("tabletop_19").robots == 19
    hall = load_scenario("lab_hall_40")
    assert (hall.robots, hall.swarm.rate_hz, hall.stack.budget_bytes) == (40, 20.0, 110)
    assert load_scenario(None).name == "randomized_clutter"


@pytest.mark.parametrize("folder", ["turtlebot3_world", "depot"])
def test_real_map_takes_a_ros_map(folder):
    path = MAPS / folder / "map.yaml"
    if not path.is_file():
        pytest.skip("shared maps not present")
    cfg = load_scenario("real_map", map=str(path))
    assert cfg.arena.kind == "map" and cfg.arena.map == str(path)
    assert cfg.arena.map_m_per_px == 0.01


def test_arena_map_loader_picks_the_pixel_semantics(tmp_path):
    from netsim.runs.swarm import scenario_arena

    # Raw mode with negate: map_server negates (255 - 10 = 245: unknown; 255 - 250 = 5: free),
    # Nav2 does not (10 free, 250 unknown).
    (tmp_path / "m.pgm").write_bytes(b"P5\n2 1\n255\n" + bytes([10, 250]))
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 1\nmode: raw\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    default = load_scenario(str(write(tmp_path, '[arena]\nkind = "map"\nmap = "m.yaml"\n')))
    assert default.arena.map_loader == "nav2"
    assert scenario_arena(default).known.tolist() == [[True, False]]
    ros1 = load_scenario(str(write(
        tmp_path, '[arena]\nkind = "map"\nmap = "m.yaml"\nmap_loader = "map_server"\n')))
    assert scenario_arena(ros1).known.tolist() == [[False, True]]


def test_missing_map_file_names_the_key(tmp_path):
    with pytest.raises(UsageError, match=r"arena\.map.*nope\.yaml.*map_server"):
        load_scenario("real_map", map=str(tmp_path / "nope.yaml"))


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("[arena]\nwidht_m = 2.0\n", r"s\.toml: unknown key arena\.widht_m; allowed keys.*width_m"),
        ("[arenas]\nkind = 'open'\n", r"s\.toml: unknown section \[arenas\]; allowed sections"),
        (
            "[swarm]\nrobots = 'ten'\n",
            r"s\.toml: swarm\.robots: got 'ten' \(string\); allowed an integer",
        ),
        ("[swarm]\nrobots = 2.5\n", r"swarm\.robots: got 2\.5 \(number\); allowed an integer"),
        ("[swarm]\nrobots = true\n", r"swarm\.robots: got True \(boolean\)"),
        (
            "[swarm]\nrobots = 0\n",
            r"swarm\.robots: got 0; allowed an integer with 1 <= value <= 4096",
        ),
        (
            "[run]\nduration_s = -1\n",
            r"run\.duration_s: got -1\.0; allowed a number with 0 < value",
        ),
        (
            "[radio]\nprofile = 'wifi6'\n",
            r"radio\.profile: got 'wifi6'; allowed one of 'espnow-v1'",
        ),
        (
            "[radio]\nloss_p = 1.5\n",
            r"radio\.loss_p: got 1\.5; allowed a number with 0 <= value <= 1",
        ),
        (
            "[stack]\nbudget_bytes = 40\n",
            r"stack\.budget_bytes: got 40; allowed an integer with 82",
        ),
        ("arena = 3\n", r"arena: got 3 \(integer\); allowed a table"),
        ("[stack\n", r"s\.toml: not valid TOML"),
        # cross-field: a budget over the radio's MTU
        (
            "[radio]\nprofile = '802.15.4'\n[stack]\nbudget_bytes = 200\n",
            r"s\.toml: stack\.budget_bytes: 200 does not fit radio 'ieee802154'; allowed 82\.\.116",
        ),
        ("[swarm]\nrobots = 6\n[contacts]\nschedule = 'ring'\nwindow_steps = 4\n",
         r"contacts: schedule 'ring' with swarm.robots n = 6, contacts.window_steps B = 4.*"
         r"allowed n >= 3 and \(B = 1 or n >= 2B\)"),
        ("[contacts]\nschedule = 'matching'\n", r"allowed 2 <= B <= n - 1"),
        ("[contacts]\nschedule = 'healing_partition'\nheal_at_s = 0.0\n",
         r"allowed n >= 2 and step_s <= heal_at_s < run.duration_s"),
    ],
)
def test_bad_files_name_file_key_value_and_range(tmp_path, text, pattern):
    path = write(tmp_path, text)
    with pytest.raises(UsageError, match=pattern):
        load_scenario(str(path))


def test_unknown_scenario_lists_builtins():
    with pytest.raises(UsageError, match="built-ins: .*randomized_clutter"):
        load_scenario("no_such_scenario")


def test_overrides_are_validated_and_name_the_flag():
    cfg = load_scenario(None)
    assert with_overrides(cfg, robots=3, seed=7).robots == 3
    assert with_overrides(cfg, robots=None).robots == cfg.robots
    with pytest.raises(UsageError, match=r"--robots: got 0; allowed"):
        with_overrides(cfg, robots=0)
    with pytest.raises(UsageError, match=r"--mapper: got 'octomap'; allowed one of 'atop'"):
        with_overrides(cfg, mapper="octomap")


def test_dotted_parameters_for_sweeps():
    cfg = apply_dotted(load_scenario(None), {"radio.range_m": 0.25, "swarm.robots": 4}, "sw.toml")
    assert (cfg.radio.range_m, cfg.robots) == (0.25, 4)
    with pytest.raises(UsageError, match=r"sw\.toml: unknown parameter 'radio\.rang_m'"):
        apply_dotted(cfg, {"radio.rang_m": 1.0}, "sw.toml")


def test_configs_are_frozen_and_checked_when_built():
    cfg = load_scenario(None)
    with pytest.raises(AttributeError):
        cfg.swarm.robots = 3  # type: ignore[misc]
    with pytest.raises(UsageError, match=r"stack\.mapper: got 'x'"):
        StackConfig(mapper="x")


def test_round_trip_is_identical():
    cfg = load_scenario("lab_hall_40")
    again = with_overrides(cfg)
    assert again == cfg


def test_cli_bad_file_exits_2_with_one_line(tmp_path):
    path = write(tmp_path, "[swarm]\nrobots = -3\n")
    proc = subprocess.run(
        [sys.executable, "-m", "netsim.cli", "budget", str(path)],
        cwd=REPO,
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(REPO), "PATH": ""},
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "s.toml: swarm.robots: got -3" in lines[0]
    assert proc.stdout == ""


# --- radio and MAC names: one registry, old spellings kept, canonical names stored ---


@pytest.mark.parametrize(
    ("text", "profile", "mac", "kind"),
    [
        ("", "espnow-v1", "default", "espnow"),
        ("[radio]\nmac = 'csma'\n", "espnow-v1", "default", "espnow"),  # the old spelling
        ("[radio]\nprofile = '802.15.4'\nmac = 'csma'\n", "ieee802154", "default", "csma-ca-154"),
        ("[radio]\nprofile = 'ieee802154'\n", "ieee802154", "default", "csma-ca-154"),
        ("[radio]\nprofile = 'ble-ext'\n", "ble-ext-adv", "default", "aloha"),
        ("[radio]\nprofile = 'espnow-v2'\nmac = 'aloha'\n", "espnow-v2", "aloha", "aloha"),
        ("[radio]\nprofile = '802.15.4'\nmac = 'csma-ca-154'\n", "ieee802154", "csma-ca-154",
         "csma-ca-154"),
        ("[radio]\nmac = 'slotted-aloha'\n", "espnow-v1", "slotted-aloha", "slotted-aloha"),
    ],
)
def test_radio_and_mac_names_are_read_from_the_registry(tmp_path, text, profile, mac, kind):
    cfg = load_scenario(str(write(tmp_path, text)))
    assert (cfg.radio.profile, cfg.radio.mac, cfg.radio.mac_kind) == (profile, mac, kind)
    assert cfg.to_dict()["radio"]["profile"] == profile  # outputs carry the canonical name
    from netsim.runs.engine_run import engine_config  # what `netsim run` hands the engine

    eng = engine_config(cfg, cfg.robots)
    assert (eng.radio, eng.mac.kind) == (profile, kind)


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("[radio]\nmac = 'csma-ca-154'\n",
         r"s\.toml: radio\.mac: 'csma-ca-154' does not run on radio\.profile 'espnow-v1'; "
         r"allowed 'default', 'aloha', 'slotted-aloha', 'espnow'$"),
        ("[radio]\nprofile = 'ble-ext'\nmac = 'espnow'\n",
         r"s\.toml: radio\.mac: 'espnow' does not run on radio\.profile 'ble-ext-adv'"),
        ("[radio]\nmac = 'tdma'\n",
         r"s\.toml: radio\.mac: got 'tdma'; allowed one of 'default', 'aloha', 'slotted-aloha', "
         r"'csma-ca-154', 'espnow' \(or 'csma' = 'default'\)"),
        ("[radio]\nprofile = 'zigbee'\n",
         r"radio\.profile: got 'zigbee'; allowed one of 'espnow-v1', 'espnow-v2', 'ieee802154', "
         r"'ble-ext-adv' \(or '802\.15\.4' = 'ieee802154', 'ble-ext' = 'ble-ext-adv'\)"),
    ],
)
def test_a_mac_foreign_to_the_radio_names_file_key_and_choices(tmp_path, text, pattern):
    with pytest.raises(UsageError, match=pattern):
        load_scenario(str(write(tmp_path, text)))


def test_radio_override_re_resolves_the_default_mac_and_round_trips():
    cfg = load_scenario("lab_hall_40", radio="802.15.4")
    assert (cfg.radio.profile, cfg.radio.mac_kind, cfg.radio.mtu_bytes) == (
        "ieee802154", "csma-ca-154", 116)
    # a sweep over radios keeps "the radio's own MAC", whatever the radio
    for spelling, kind in (("ble-ext", "aloha"), ("espnow-v2", "espnow"), ("802.15.4",
                                                                           "csma-ca-154")):
        swept = apply_dotted(load_scenario(None), {"radio.profile": spelling}, "sweep.toml")
        assert swept.radio.mac_kind == kind
        assert with_overrides(swept, seed=1).radio == swept.radio
    with pytest.raises(UsageError, match=r"sweep\.toml: radio\.mac: 'espnow' does not run"):
        apply_dotted(load_scenario(None), {"radio.mac": "espnow", "radio.profile": "ble-ext"},
                     "sweep.toml")


def test_mapper_merge_and_budget_names_come_from_the_stack():
    from netsim_protocol._generated import LIMITS_BUDGET_MIN_BYTES
    from netsim_protocol.lattice import MERGES
    from netsim_protocol.mappers import MAPPERS

    from netsim import scenario
    from netsim.cstack import node

    assert scenario.MAPPERS == tuple(MAPPERS) and scenario.MERGES == tuple(MERGES)
    assert scenario.BUDGET_MIN_BYTES == LIMITS_BUDGET_MIN_BYTES
    assert scenario.FIRMWARE_MAPPERS == tuple(node.FIRMWARE_MAPPERS)
    assert set(scenario.FIRMWARE_MAPPERS) <= set(MAPPERS)
    assert set(scenario.FIRMWARE_MERGES) <= set(MERGES)


def test_swarms_of_two_byte_ids_are_accepted_up_to_the_schema_limit():
    # Wire v2 ids are u16 (decision 0812): a 1000-robot swarm is a valid scenario, and the
    # schema's own cap (4096) is refused naming the key.
    cfg = apply_dotted(load_scenario(None), {"swarm.robots": 1000}, "big.toml")
    assert cfg.robots == 1000
    with pytest.raises(UsageError, match=r"swarm\.robots: got 4097; allowed .*<= 4096"):
        apply_dotted(load_scenario(None), {"swarm.robots": 4097}, "big.toml")


# --- dissemination policy and [stack.digest] ---


def test_dissemination_and_digest_table_reach_the_node_config(tmp_path):
    from netsim.runs.swarm import make_node

    cfg = load_scenario(str(write(tmp_path, (
        '[stack]\ndissemination = "digest"\n'
        "[stack.digest]\nimin_ticks = 4\nimax_ticks = 64\nk = 2\n"
        "answer_blocks_per_tick = 3\nentries_per_tick = 5\n"))))
    assert cfg.stack.dissemination == "digest"
    node = make_node(cfg, 0, 3, 2)
    d = node.config.digest
    assert node.config.dissemination == "digest"
    assert (d.imin_ticks, d.imax_ticks, d.k, d.answer_blocks_per_tick,
            d.entries_per_tick) == (4, 64, 2, 3, 5)
    assert with_overrides(cfg) == cfg  # round trip through to_dict
    again = apply_dotted(cfg, {"stack.digest.k": 7, "stack.dissemination": "paper"}, "sweep")
    assert again.stack_digest.k == 7 and again.stack.dissemination == "paper"
    assert load_scenario(None).stack.dissemination == "digest"


@pytest.mark.parametrize(("text", "pattern"), [
    ('[stack]\ndissemination = "gossip"\n', r"stack\.dissemination: got 'gossip'; allowed one of"),
    ("[stack.digest]\nk = 0\n", r"stack\.digest\.k: got 0; allowed an integer with 1"),
    ("[stack.digest]\nimin_ticks = 3\nimax_ticks = 9\n",
     r"stack\.digest\.imax_ticks must be imin_ticks \* 2\^d"),
    ("[stack.digest]\nentries_per_tick = 256\n", r"stack\.digest\.entries_per_tick: got 256"),
    ("[stack.digest]\nfoo = 1\n", r"unknown key stack\.digest\.foo"),
])
def test_bad_dissemination_values_name_the_key(tmp_path, text, pattern):
    with pytest.raises(UsageError, match=pattern):
        load_scenario(str(write(tmp_path, text)))


@pytest.mark.parametrize(("contacts", "imax", "ok"), [
    ('schedule = "ring"\nwindow_steps = 4\n', 8, True),     # 4 one-tick steps: 2 B = 8
    ('schedule = "ring"\nwindow_steps = 4\n', 4, False),
    ('schedule = "line"\nwindow_steps = 2\nstep_s = 0.12\n', 16, True),  # 0.24 s: 5 ticks, 2 B = 10
    ('schedule = "line"\nwindow_steps = 2\nstep_s = 0.12\n', 8, False),
    ('schedule = "radio"\nwindow_steps = 4\n', 2, True),    # B unknown: nothing to check
])
def test_digest_imax_at_least_twice_the_scripted_window(tmp_path, contacts, imax, ok):
    """Decision 0866: the precondition imax_ticks >= 2 B of 0839, B in ticks, where the
    scenario states B; the error names the key and the figures."""
    text = (f"[swarm]\nrobots = 12\n[contacts]\n{contacts}"
            f"[stack.digest]\nimin_ticks = 2\nimax_ticks = {imax}\n")
    if ok:
        assert load_scenario(str(write(tmp_path, text))).stack_digest.imax_ticks == imax
        return
    with pytest.raises(UsageError, match=r"stack\.digest\.imax_ticks: got \d+; .*imax_ticks "
                                         r">= 2 B = \d+"):
        load_scenario(str(write(tmp_path, text)))
    # Another policy has no Trickle timer: the same contacts are fine.
    paper = load_scenario(str(write(tmp_path, text + '[stack]\ndissemination = "paper"\n')))
    assert paper.stack.dissemination == "paper"


@pytest.mark.parametrize("policy", ["paper", "refresh", "digest"])
def test_firmware_stack_runs_every_policy(tmp_path, policy):
    """[stack] impl = "firmware" with each policy: the C node gets the policy and the
    [stack.digest] parameters (netsim/cstack/node.py), and a short run goes through."""
    from netsim.cstack import node as fw
    from netsim.runs.engine_run import run_simulation
    from netsim.runs.swarm import make_node

    if not fw.available():
        pytest.skip("firmware binding not built")
    cfg = load_scenario(str(write(tmp_path, (
        f'[stack]\nimpl = "firmware"\ndissemination = "{policy}"\n'
        "[stack.digest]\nimin_ticks = 4\nimax_ticks = 64\nk = 2\n"
        "answer_blocks_per_tick = 3\nentries_per_tick = 5\n"))))
    node = make_node(cfg, 0, 3, 2)
    assert isinstance(node, fw.FirmwareNode)
    c = node._node.cfg
    assert c.dissemination == fw.FIRMWARE_DISSEMINATIONS[policy]
    assert (c.digest.imin_ticks, c.digest.imax_ticks, c.digest.k,
            c.digest.answer_blocks_per_tick, c.digest.entries_per_tick) == (4, 64, 2, 3, 5)
    result = run_simulation(with_overrides(cfg, robots=3, duration=1.5, seed=1))
    assert result.summary["stack"] == "firmware"

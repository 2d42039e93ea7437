"""cffi (API mode) builder of `netsim._firmware`, the Python binding of the C firmware core.

`pip install -e .` runs it through setup.py's `cffi_modules`; `python
firmware/binding/build_ffi.py` builds the module in place (into netsim/) without pip.
The binding is compiled with the wire's map limit (NS_CFG_MAX_TILES = 65535, u16 tile ids)
instead of the ESP32 image's 625 tiles, so the simulator can run the firmware stack on its
arenas; everything else is the same core. A node's per-tile arrays are not part of that limit:
each FirmwareNode allocates exactly ns_node_arena_bytes(tiles_x, tiles_y) for its own map
(decision 0885), and each C robot or FirmwareTfc ns_robot_arena_bytes / ns_tfc_arena_bytes for
its controller's search arrays (decision 0905); what NS_CFG_MAX_TILES still sizes is the
digest's tree state in ns_node_t.
"""

from __future__ import annotations

import os
import sys

from cffi import FFI

HERE = os.path.dirname(os.path.abspath(__file__))
FIRMWARE = os.path.dirname(HERE)
ROOT = os.path.dirname(FIRMWARE)

#: Largest map the binding's nodes hold: the wire's 65535 tiles (u16 tile ids; e.g. 255 x 257
#: tiles = 40.8 m x 41.1 m at 2 cm cells). Per-robot map memory follows the run's map, not this.
BINDING_MAX_TILES = 65535

CORE = ["ns_mem", "ns_crc", "ns_codec", "ns_map", "ns_atop", "ns_merge", "ns_digest", "ns_pde",
        "ns_node", "ns_sha256", "ns_auth", "ns_fixed", "ns_ekf", "ns_sense", "ns_robot"]

#: The project's elementary functions (ns_detmath.h, for the differential tests), the TFC
#: controller and its frontier planner (ns_tfc.h), and the neighbour table (ns_nbr.h).
CORE += ["ns_detmath", "ns_tfc", "ns_tfc_plan", "ns_nbr"]

CDEF = """
typedef enum {
    NS_OK = 0, NS_ERR_SHORT = -1, NS_ERR_CRC = -2, NS_ERR_BAD_VERSION = -3,
    NS_ERR_BAD_FLAGS = -4, NS_ERR_RANGE = -5, NS_ERR_NON_CANONICAL = -6,
    NS_ERR_TRAILING = -7, NS_ERR_OVERSIZE = -8, NS_ERR_BAD_TAG = -9, NS_ERR_REPLAY = -10,
    NS_ERR_UNKNOWN_SENDER = -11, NS_ERR_UNAUTHENTICATED = -12, NS_ERR_ARG = -13
} ns_err_t;

#define NS_CFG_MAX_TILES ...
#define NS_CFG_REFINE_SLOTS ...
#define NS_CFG_MAX_FRAME_BYTES ...
#define NS_CFG_MAX_BEAMS ...
#define NS_REJECT_SLOTS ...

typedef struct {
    uint8_t flags; uint8_t version; uint16_t sender_id; uint16_t seq;
    int16_t pose_x_cm; int16_t pose_y_cm; uint8_t pose_heading; uint8_t record_count;
} ns_header_t;

typedef struct {
    uint16_t tile_id; uint16_t version; uint8_t enc; uint8_t fine; uint8_t quadrant;
    uint8_t refined; uint64_t cover; uint8_t cells[64];
} ns_record_t;

typedef struct { uint8_t level; uint16_t index; uint32_t hash; } ns_digest_entry_t;

typedef struct { int32_t x0; int32_t y0; int32_t x1; int32_t y1; uint8_t hit; } ns_beam_t;
typedef struct { int32_t x_cm; int32_t y_cm; int32_t heading; } ns_pose_t;

/* Dissemination (ns_pde.h, ns_digest.h; decision 0810). */
#define NS_DISSEM_PAPER ...
#define NS_DISSEM_REFRESH ...
#define NS_DISSEM_DIGEST ...
#define NS_CFG_DIGEST_MAX_ENTRIES ...
typedef struct {
    uint32_t imin_ticks; uint32_t imax_ticks; uint8_t k; uint8_t answer_blocks_per_tick;
    uint8_t entries_per_tick;
} ns_digest_config_t;

typedef struct {
    uint16_t robot_id; uint16_t tiles_x; uint16_t tiles_y; uint16_t budget_bytes;
    uint8_t mapper; uint16_t refresh_every_ticks; uint8_t dissemination;
    ns_digest_config_t digest;
} ns_node_config_t;

typedef struct { uint16_t tiles_x; uint16_t tiles_y; uint32_t n_changed; ...; } ns_map_t;

/* Only what Python reads (its Trickle timer, ns_trickle_t, stays the compiler's). */
typedef struct {
    uint8_t root_level; uint32_t level_nodes[5]; uint32_t n_pending_entries;
    uint32_t n_pending_answers; uint32_t tiles_rehashed;
    ...;
} ns_digest_t;

typedef struct {
    ns_node_config_t cfg;
    uint32_t tick_index;
    uint16_t seq;
    uint32_t rejected[16];
    uint8_t observing;
    uint32_t digest_entries_sent;
    uint32_t digest_entries_received;
    uint32_t answer_records_sent;
    ns_digest_t digest;
    ns_map_t map;
    ...;
} ns_node_t;

ns_err_t ns_crc32(const uint8_t *buf, size_t len, uint32_t *out);
ns_err_t ns_digest_refresh(ns_digest_t *d, const ns_map_t *map);
ns_err_t ns_digest_hash(const ns_digest_t *d, const ns_map_t *map, uint32_t level,
                        uint32_t index, uint32_t *hash);
int32_t ns_digest_next_entry(const ns_digest_t *d, uint32_t from);
int32_t ns_digest_next_answer(const ns_digest_t *d, uint32_t from);
void ns_digest_node_of(const ns_digest_t *d, uint32_t flat, uint32_t *level, uint32_t *index);

ns_err_t ns_crc16(const uint8_t *buf, size_t len, uint16_t *out);
size_t ns_node_arena_bytes(uint16_t tiles_x, uint16_t tiles_y);
ns_err_t ns_node_init(ns_node_t *node, const ns_node_config_t *cfg, uint64_t *arena,
                      size_t arena_bytes);
ns_err_t ns_node_tick(ns_node_t *node, uint32_t now_ms, const ns_pose_t *pose,
                      const ns_beam_t *beams, size_t n_beams, uint8_t *out, size_t cap,
                      size_t *out_len);
ns_err_t ns_node_on_packet(ns_node_t *node, const uint8_t *buf, size_t len, uint32_t now_ms);
typedef struct { ns_err_t err; ns_header_t h; uint32_t tile_end; ...; }
    ns_frame_check_t;
ns_err_t ns_frame_check(const uint8_t *buf, size_t len, ns_frame_check_t *chk);
ns_err_t ns_node_on_checked(ns_node_t *node, const ns_frame_check_t *chk);
ns_err_t ns_node_on_decoded(ns_node_t *node, const ns_frame_check_t *chk,
                            const ns_record_t *recs, size_t n_recs);
ns_err_t ns_node_set_observing(ns_node_t *node, uint8_t observing);
ns_err_t ns_node_take_changed(ns_node_t *node, uint16_t *out, size_t cap, size_t *n);
ns_err_t ns_node_coarse_views(const ns_node_t *node, const uint16_t *tiles, size_t n,
                              uint8_t *out);
ns_err_t ns_bind_take_views(ns_node_t *node, uint16_t *tiles, size_t cap, size_t *n,
                            uint8_t *views);
ns_err_t ns_bind_export(const ns_node_t *node, uint8_t *coarse, size_t coarse_cap,
                        uint8_t *fine, size_t fine_cap, uint16_t *fine_tiles,
                        size_t fine_tiles_cap, uint32_t *n_stored, uint8_t *refined,
                        size_t refined_cap);
ns_err_t ns_bind_decode(const uint8_t *buf, size_t len, ns_header_t *hdr,
                        ns_record_t *recs, size_t cap, size_t *n,
                        ns_digest_entry_t *digest, size_t digest_cap, size_t *n_digest);
ns_err_t ns_bind_encode(const ns_header_t *hdr, const ns_record_t *recs, size_t n,
                        const ns_digest_entry_t *digest, size_t n_digest,
                        uint8_t *out, size_t cap, size_t *len);

/* The authenticated mode (ns_auth.h, docs/auth.md). */
#define NS_CFG_AUTH_MAX_ROSTER ...
#define NS_CFG_TFC_MAX_NEIGHBOURS ...
typedef struct { uint8_t key[16]; uint32_t n; ...; } ns_auth_config_t;
typedef struct { uint32_t n; ...; } ns_auth_replay_t;
ns_err_t ns_auth_config_init(ns_auth_config_t *cfg, const uint8_t *key, const uint16_t *ids,
                             size_t n);
ns_err_t ns_auth_roster_slot(const ns_auth_config_t *cfg, uint16_t id, uint32_t *slot);
ns_err_t ns_auth_replay_init(ns_auth_replay_t *rp, const ns_auth_config_t *cfg);
ns_err_t ns_auth_replay_accept(ns_auth_replay_t *rp, uint16_t sender, uint64_t counter);
ns_err_t ns_auth_replay_export(const ns_auth_replay_t *rp, uint8_t *out, size_t cap,
                               size_t *len);
ns_err_t ns_auth_replay_import(ns_auth_replay_t *rp, const ns_auth_config_t *cfg,
                               const uint8_t *buf, size_t len);
ns_err_t ns_auth_seal(const ns_auth_config_t *cfg, uint64_t counter, const uint8_t *plain,
                      size_t plain_len, uint8_t *out, size_t cap, size_t *out_len);
ns_err_t ns_auth_open(const ns_auth_config_t *cfg, const ns_auth_replay_t *rp,
                      const uint8_t *buf, size_t len, uint8_t *plain, size_t cap,
                      size_t *plain_len, uint16_t *sender, uint64_t *counter);
ns_err_t ns_auth_on_packet(ns_node_t *node, const ns_auth_config_t *cfg,
                           ns_auth_replay_t *rp, const uint8_t *buf, size_t len,
                           uint32_t now_ms);
ns_err_t ns_plaus_clip_frame(const uint8_t *buf, size_t len, uint8_t occ_cap,
                             uint8_t free_cap, uint8_t *out, size_t cap, size_t *out_len);
/* Q16.16 arithmetic, the BA-EKF, sensing and the fused robot tick (ns_fixed.h, ns_ekf.h,
 * ns_sense.h, ns_robot.h). */
#define NS_CFG_EKF_MAX_UPDATES ...
int32_t ns_fx_sat(int64_t v);
int32_t ns_fx_add(int32_t a, int32_t b);
int32_t ns_fx_sub(int32_t a, int32_t b);
int32_t ns_fx_neg(int32_t a);
int32_t ns_fx_abs(int32_t a);
int32_t ns_fx_from_int(int64_t v);
int32_t ns_fx_to_int_round(int32_t raw);
int32_t ns_fx_floor_int(int32_t raw);
int32_t ns_fx_mul(int32_t a, int32_t b);
ns_err_t ns_fx_div(int32_t a, int32_t b, int32_t *out);
int32_t ns_fx_div_int(int32_t a, uint32_t k);
int32_t ns_fx_wrap_angle(int32_t theta);
int32_t ns_fx_sin(int32_t theta);
int32_t ns_fx_cos(int32_t theta);
ns_err_t ns_fx_isqrt(int32_t a, int32_t *out);

typedef struct {
    int32_t predict_cycles; int32_t march_setup_cycles; int32_t march_step_cycles;
    int32_t update_cycles; int32_t consider_predict_cycles; int32_t consider_update_cycles;
} ns_ekf_cost_t;
typedef struct {
    int32_t odom_frac2_q; int32_t odom_floor_q; int32_t gyro_var_q; int32_t range_var_q;
    int32_t max_range_q; int32_t cell_q; int32_t surface_q; int32_t floor_xy_q;
    int32_t floor_th_q; int32_t follow_q; int32_t odom_scale_q; int32_t bias_var_q;
    int32_t bias_walk_q; uint16_t k_max; uint8_t heading_consider; uint8_t contact_range_mm;
    int32_t cycle_budget; ns_ekf_cost_t cost;
} ns_ekf_config_t;
typedef struct {
    ns_ekf_config_t cfg; int32_t x_q; int32_t y_q; int32_t th_q; int32_t p[3][3];
    int32_t c[3][3]; int32_t m[3][3]; int32_t u[3]; int32_t w[3]; int32_t pbb;
    int64_t nis_sum_q;
    int64_t credit; uint64_t cycles_used; uint32_t updates_applied; uint32_t updates_rejected;
} ns_ekf_t;
typedef struct { int32_t range_q; int32_t h[3]; int32_t steps; } ns_ekf_expected_t;
ns_err_t ns_ekf_config_default(ns_ekf_config_t *cfg, int32_t max_range_q);
ns_err_t ns_ekf_init(ns_ekf_t *ekf, const ns_ekf_config_t *cfg, int32_t x_q, int32_t y_q,
                     int32_t th_q, int32_t var_xy_q, int32_t var_th_q);
ns_err_t ns_ekf_predict(ns_ekf_t *ekf, int32_t d_left_q, int32_t d_right_q,
                        int32_t dtheta_crad_q);
ns_err_t ns_ekf_expected(const ns_ekf_t *ekf, int32_t beam_angle_crad_q,
                         const ns_map_t *map, ns_ekf_expected_t *out, uint8_t *usable);
ns_err_t ns_ekf_update_one(ns_ekf_t *ekf, int32_t measured_q, const ns_ekf_expected_t *exp,
                           uint8_t *accepted);
ns_err_t ns_ekf_step(ns_ekf_t *ekf, int32_t d_left_q, int32_t d_right_q,
                     int32_t dtheta_crad_q, const int32_t *ranges_cm_q, const uint8_t *hits,
                     const int32_t *angles_crad_q, size_t n, const ns_map_t *map,
                     uint32_t *applied);

typedef struct { int32_t x_cm; int32_t y_cm; } ns_neighbour_pos_t;
ns_err_t ns_sense(int32_t x_cm_q, int32_t y_cm_q, int32_t theta_crad_q,
                  const int32_t *ranges_mm, const uint8_t *hits, const int32_t *angles_crad_q,
                  size_t n, int32_t max_range_mm, const ns_neighbour_pos_t *neighbours,
                  size_t n_neighbours, int32_t envelope_cm, ns_beam_t *beams, size_t cap,
                  size_t *n_out, uint8_t *masked);
ns_err_t ns_heading_256(int32_t theta_crad_q, int32_t *heading);

ns_err_t ns_robot_scratch_bytes(size_t *bytes);
"""

# The fused robot (ns_robot.h) embeds the controller and the neighbour table: declared after
# them.
CDEF_ROBOT = """
typedef struct {
    uint16_t n_beams; int32_t ekf_angles_crad_q[...]; int32_t sense_angles_crad_q[...];
    int32_t tfc_angles_rad[...]; int32_t max_range_mm; int32_t envelope_cm;
    uint32_t calibration_ticks; uint32_t nbr_max_age_ms;
} ns_robot_config_t;
typedef struct {
    ns_robot_config_t cfg; ns_ekf_t ekf; ns_tfc_t tfc; ns_nbr_table_t table; ns_node_t *node;
    uint32_t tick; ns_beam_t beams[...]; size_t n_beams_out; uint8_t masked[...];
    int32_t pose_q[3]; ns_pose_t header_pose; uint32_t ekf_applied; size_t n_neighbours;
    int32_t v_m_s; int32_t omega_rad_s; uint32_t frames_accepted;
    ...;
} ns_robot_t;
size_t ns_robot_arena_bytes(uint16_t tiles_x, uint16_t tiles_y);
ns_err_t ns_robot_init(ns_robot_t *robot, const ns_robot_config_t *cfg,
                       const ns_ekf_config_t *ekf_cfg, const ns_tfc_config_t *tfc_cfg,
                       ns_node_t *node, uint64_t *arena, size_t arena_bytes, int32_t x_q,
                       int32_t y_q, int32_t th_q, int32_t var_xy_q, int32_t var_th_q);
ns_err_t ns_robot_tick(ns_robot_t *robot, uint32_t now_ms, int32_t d_left_q,
                       int32_t d_right_q, int32_t dtheta_crad_q, const int32_t *ranges_cm_q,
                       const int32_t *ranges_mm, const int32_t *ranges_m, const uint8_t *hits,
                       const int32_t *pose_override_q, uint8_t *out, size_t cap,
                       size_t *out_len, int32_t *v_m_s, int32_t *omega_rad_s);
ns_err_t ns_robot_on_packet(ns_robot_t *robot, const uint8_t *buf, size_t len,
                            uint32_t now_ms);
ns_err_t ns_bind_deliver(ns_robot_t *const *robots, size_t n_robots, const uint8_t *buf,
                         size_t len, uint32_t now_ms, const uint32_t *receivers,
                         const uint8_t *outcomes, size_t n_rx);
typedef struct {
    uint8_t *out; size_t cap; size_t out_len; double *cmd_out; double *odo_acc;
    double *gyro_acc; int64_t cycles_per_beam; int64_t base_cycles; int64_t cycles_delta;
} ns_bind_tick_io_t;
ns_err_t ns_bind_tick(ns_robot_t *robot, ns_bind_tick_io_t *io, uint32_t now_ms,
    double d_left_m, double d_right_m, double gyro_rad, int from_acc, double bias_rad_s,
    double dt_s, const int32_t *ranges_cm_q, const int32_t *ranges_mm, const int32_t *ranges_m,
    const uint8_t *hits, const int32_t *pose_override_q, uint8_t *mask_out);
ns_err_t ns_bind_q16(const double *in, size_t n, int32_t *out);
void ns_crc32_tables_init(void);
"""


CDEF += """
/* The TFC controller and the neighbour table (ns_tfc.h); ns_tfc_real_t is raw Q16.16. */
#define NS_CFG_TFC_MAX_NEIGHBOURS ...
#define NS_CFG_TFC_QUEUE_CELLS ...
typedef int32_t ns_tfc_real_t;
typedef struct {
    int32_t v_max_m_s; int32_t omega_max_rad_s; int32_t heading_gain; int32_t w_frontier;
    int32_t w_repulse; int32_t w_separation; int32_t w_cohesion; int32_t repulse_range_m;
    int32_t separation_m; int32_t safety_slow_m; int32_t safety_stop_m; int32_t radio_range_m;
    int32_t cohesion_frac; uint32_t k_neighbours; uint32_t replan_every_ticks;
    uint32_t bfs_max_cells; uint32_t lookahead_cells; uint32_t min_known_cells;
    uint32_t done_after_plans; uint32_t cell_budget; uint32_t queue_cells;
} ns_tfc_config_t;
typedef struct { int32_t x_m; int32_t y_m; int32_t heading_rad; } ns_tfc_pose_t;
typedef struct { int32_t x_m; int32_t y_m; } ns_tfc_point_t;
typedef struct { uint32_t max_tiles; uint8_t active; ...; } ns_tfc_search_t;
typedef struct {
    ns_tfc_config_t cfg; uint8_t done; uint8_t wander; uint8_t has_target; int32_t target_cx;
    int32_t target_cy; uint32_t searches; uint32_t empty_plans; int64_t last_plan;
    uint64_t search_cells; uint32_t path_len; ns_tfc_search_t search;
    ...;
} ns_tfc_t;
ns_err_t ns_tfc_config_default(ns_tfc_config_t *cfg);
size_t ns_tfc_arena_bytes(uint16_t tiles_x, uint16_t tiles_y);
ns_err_t ns_tfc_init(ns_tfc_t *tfc, const ns_tfc_config_t *cfg, uint64_t *arena,
                     size_t arena_bytes);
ns_err_t ns_tfc_set_wander(ns_tfc_t *tfc, uint8_t wander);
ns_err_t ns_tfc_command(ns_tfc_t *tfc, const ns_node_t *node, uint32_t tick,
                        const ns_tfc_pose_t *pose, const int32_t *ranges_m,
                        const uint8_t *hits, const int32_t *angles_rad, size_t n_beams,
                        const ns_tfc_point_t *neighbours, size_t n_neighbours, int32_t *v_m_s,
                        int32_t *omega_rad_s);
ns_err_t ns_tfc_plan(ns_tfc_t *tfc, const ns_node_t *node, int64_t start_cx,
                     int64_t start_cy);
ns_err_t ns_tfc_path(const ns_tfc_t *tfc, int32_t *xy, size_t cap_cells, size_t *n);
ns_err_t ns_tfc_atan2(int32_t y, int32_t x, int32_t *out);
ns_err_t ns_tfc_hypot(int32_t dx, int32_t dy, uint32_t *out);
ns_err_t ns_tfc_scratch_bytes(size_t *bytes);
size_t ns_tfc_search_bytes(void);

typedef struct { uint16_t own_id; uint32_t max_age_ms; uint32_t n; ...; } ns_nbr_table_t;
typedef struct { uint16_t id; int32_t x_cm; int32_t y_cm; } ns_nbr_pos_t;
ns_err_t ns_nbr_init(ns_nbr_table_t *table, uint16_t own_id, uint32_t max_age_ms);
ns_err_t ns_nbr_note(ns_nbr_table_t *table, uint16_t sender_id, int32_t x_cm, int32_t y_cm,
                     int32_t heading, uint32_t now_ms);
ns_err_t ns_nbr_note_frame(ns_nbr_table_t *table, const uint8_t *buf, size_t len,
                           uint32_t now_ms);
ns_err_t ns_nbr_positions(const ns_nbr_table_t *table, uint32_t now_ms, ns_nbr_pos_t *out,
                          size_t cap, size_t *n);
"""


CDEF += CDEF_ROBOT



def header_declarations(name: str) -> str:
    """Return a header of firmware/include without its preprocessor lines, for `cdef`.

    cffi's parser takes declarations and comments but not `#ifndef` guards or a float
    `#define`; a header made only of prototypes is bound as it is, not restated here, so the
    binding cannot drift from it.
    """
    with open(os.path.join(FIRMWARE, "include", name), encoding="utf-8") as f:
        return "".join(line for line in f if not line.lstrip().startswith("#"))


# The project's elementary functions (ns_detmath.h), for the differential tests.
CDEF += header_declarations("ns_detmath.h")


def make_builder(absolute: bool) -> FFI:
    """Return the FFI builder; setuptools wants repo-relative sources, compile() absolute ones."""

    def name(*parts: str) -> str:
        path = os.path.join(FIRMWARE, *parts)
        return path if absolute else os.path.relpath(path, ROOT).replace(os.sep, "/")

    builder = FFI()
    builder.cdef(CDEF)
    builder.set_source(
        "netsim._firmware",
        '#include "ns_node.h"\n#include "ns_crc.h"\n#include "ns_binding.h"\n'
        '#include "ns_auth.h"\n#include "ns_robot.h"\n#include "ns_tfc.h"\n'
        '#include "ns_nbr.h"\n#include "ns_detmath.h"\n#include "ns_digest.h"\n',
        sources=[name("src", f"{m}.c") for m in CORE] + [name("binding", "ns_binding.c")],
        include_dirs=[name(d) for d in ("include", "src", "binding")],
        define_macros=[("NS_CFG_MAX_TILES", str(BINDING_MAX_TILES)),
                       ("NS_CFG_DIGEST_MAX_ENTRIES", "255"),
                       # the changed set the meters read (decision 0910)
                       ("NS_CFG_CHANGED_SET", "1"),
                       # the digest's per-tile hash cache (decision 0992)
                       ("NS_CFG_TILE_HASH_CACHE", "1"),
                       # the CRC-32 eight bytes per step (decision 1010)
                       ("NS_CFG_CRC32_SLICE8", "1"),
                       # a frame's records decoded once for all receivers (decision 1010)
                       ("NS_CFG_DECODED_RX", "1")],
        # -ffp-contract=off: no fused multiply-add, so every product and sum rounds as in
        # Python (docs/decisions/0801-determinism-rule.md).
        extra_compile_args=["-std=c99", "-O2", "-ffp-contract=off"],
        # sqrt (ns_detmath, correctly rounded by IEEE 754; only the differential tests call
        # it): the only libm function the core calls.
        libraries=["m"],
        # The stable ABI only: one abi3 wheel serves CPython 3.11 and later (setup.py).
        py_limited_api=True,
    )
    return builder


# setup.py runs from the repo root, where the relative names resolve.
ffibuilder = make_builder(absolute=False)

if __name__ == "__main__":
    # In-place build for a checkout without `pip install -e .`.
    tmp = os.path.join(ROOT, "build", "cffi")
    out = make_builder(absolute=True).compile(tmpdir=tmp, verbose=False)
    # The same file name as `pip install -e .` produces, so neither build can shadow the
    # other (Python would prefer an interpreter-tagged name over abi3); other copies go.
    target = os.path.join(ROOT, "netsim", "_firmware.abi3.so")
    for old in os.listdir(os.path.join(ROOT, "netsim")):
        if old.startswith("_firmware.") and old.endswith(".so"):
            os.remove(os.path.join(ROOT, "netsim", old))
    os.replace(out, target)
    print(target, file=sys.stderr)

#include "ns_node.h"

#include "ns_internal.h"
#include "ns_merge.h"

ns_err_t ns_node_config_default(ns_node_config_t *cfg, uint16_t robot_id, uint16_t tiles_x,
                                uint16_t tiles_y)
{
    if (cfg == NULL) {
        return NS_ERR_ARG;
    }
    cfg->robot_id = robot_id;
    cfg->tiles_x = tiles_x;
    cfg->tiles_y = tiles_y;
    cfg->budget_bytes = NS_CFG_BUDGET_DEFAULT_BYTES;
    cfg->mapper = NS_MAPPER_ATOP;
    cfg->refresh_every_ticks = NS_LIMITS_REFRESH_EVERY_TICKS;
    cfg->dissemination = NS_DISSEM_REFRESH;
    cfg->digest.imin_ticks = NS_DIGEST_IMIN_TICKS;
    cfg->digest.imax_ticks = NS_DIGEST_IMAX_TICKS;
    cfg->digest.k = NS_DIGEST_K;
    cfg->digest.answer_blocks_per_tick = NS_DIGEST_ANSWER_BLOCKS_PER_TICK;
    cfg->digest.entries_per_tick = NS_DIGEST_ENTRIES_PER_TICK;
    return NS_OK;
}

size_t ns_node_arena_bytes(uint16_t tiles_x, uint16_t tiles_y)
{
    uint32_t n = (uint32_t)tiles_x * tiles_y;
    if (n == 0u || n > NS_CFG_MAX_TILES) {
        return 0;
    }
    return NS_NODE_ARENA_BYTES(n);
}

ns_err_t ns_node_init(ns_node_t *node, const ns_node_config_t *cfg, uint64_t *arena,
                      size_t arena_bytes)
{
    ns_err_t err;
    size_t map_bytes;
    if (node == NULL || cfg == NULL || arena == NULL ||
        ns_node_arena_bytes(cfg->tiles_x, cfg->tiles_y) == 0u ||
        arena_bytes < ns_node_arena_bytes(cfg->tiles_x, cfg->tiles_y) ||
        cfg->robot_id == NS_SENDER_ID_RESERVED ||
        cfg->budget_bytes < NS_LIMITS_BUDGET_MIN_BYTES ||
        cfg->budget_bytes > NS_CFG_MAX_FRAME_BYTES ||
        (cfg->mapper != NS_MAPPER_ATOP && cfg->mapper != NS_MAPPER_BRESENHAM) ||
        cfg->tiles_x == 0u || cfg->tiles_y == 0u || cfg->refresh_every_ticks == 0u ||
        (uint32_t)cfg->tiles_x * cfg->tiles_y > NS_CFG_MAX_TILES ||
        cfg->dissemination >= NS_DISSEM_COUNT ||
        (cfg->dissemination == NS_DISSEM_DIGEST &&
         (ns_digest_config_check(&cfg->digest) != NS_OK ||
          cfg->digest.entries_per_tick > NS_CFG_DIGEST_MAX_ENTRIES))) {
        return NS_ERR_ARG;
    }
    ns_mem_copy(&node->cfg, cfg, sizeof node->cfg);
    node->tick_index = 0;
    node->seq = 0;
    node->observing = 1u;
    ns_mem_zero(node->rejected, sizeof node->rejected);
    node->digest_entries_sent = 0;
    node->digest_entries_received = 0;
    node->answer_records_sent = 0;
    err = ns_pde_init(&node->pde);
    if (err == NS_OK) {
        /* Every policy holds the tree's shape; only digest runs its timer and hashes. */
        ns_digest_config_t dc;
        ns_mem_copy(&dc, &cfg->digest, sizeof dc); /* no struct copy: it can become memcpy */
        if (cfg->dissemination != NS_DISSEM_DIGEST) {
            dc.imin_ticks = NS_DIGEST_IMIN_TICKS;
            dc.imax_ticks = NS_DIGEST_IMAX_TICKS;
            dc.k = NS_DIGEST_K;
            dc.answer_blocks_per_tick = NS_DIGEST_ANSWER_BLOCKS_PER_TICK;
            dc.entries_per_tick = NS_DIGEST_ENTRIES_PER_TICK;
        }
        err = ns_digest_init(&node->digest, &dc, cfg->robot_id,
                             (uint32_t)cfg->tiles_x * cfg->tiles_y);
    }
    /* The map's arrays first, then the mapper's (NS_MAP_ARENA_BYTES is a multiple of 8). */
    map_bytes = NS_MAP_ARENA_BYTES((uint32_t)cfg->tiles_x * cfg->tiles_y);
    if (err == NS_OK) {
        err = ns_mapper_init(&node->mapper, (uint32_t)cfg->tiles_x * cfg->tiles_y,
                             arena + map_bytes / 8u, arena_bytes - map_bytes);
    }
    if (err == NS_OK) {
        err = ns_map_init(&node->map, cfg->tiles_x, cfg->tiles_y, arena, map_bytes);
    }
    return err;
}

#if NS_CFG_CHANGED_SET
ns_err_t ns_node_take_changed(ns_node_t *node, uint16_t *out, size_t cap, size_t *n)
{
    if (node == NULL) {
        return NS_ERR_ARG;
    }
    return ns_map_take_changed(&node->map, out, cap, n);
}

ns_err_t ns_node_coarse_views(const ns_node_t *node, const uint16_t *tiles, size_t n,
                              uint8_t *out)
{
    size_t i;
    if (node == NULL || ((tiles == NULL || out == NULL) && n > 0u)) {
        return NS_ERR_ARG;
    }
    for (i = 0; i < n; i++) {
        if (tiles[i] >= node->map.n_tiles) {
            return NS_ERR_ARG;
        }
    }
    for (i = 0; i < n; i++) {
        ns_mem_copy(out + i * NS_TILE_CELLS, node->map.coarse[tiles[i]], NS_TILE_CELLS);
    }
    return NS_OK;
}
#endif

ns_err_t ns_node_set_observing(ns_node_t *node, uint8_t observing)
{
    if (node == NULL) {
        return NS_ERR_ARG;
    }
    node->observing = (observing != 0u) ? 1u : 0u;
    return NS_OK;
}

ns_err_t ns_node_tick(ns_node_t *node, uint32_t now_ms, const ns_pose_t *pose,
                      const ns_beam_t *beams, size_t n_beams, uint8_t *out, size_t cap,
                      size_t *out_len)
{
    ns_header_t hdr;
    ns_pde_policy_t pol;
    ns_pde_sent_t sent;
    ns_err_t err;
    (void)now_ms;
    if (node == NULL || pose == NULL || out == NULL || out_len == NULL ||
        n_beams > NS_CFG_MAX_BEAMS || (beams == NULL && n_beams > 0u) ||
        pose->x_cm < -32768 || pose->x_cm > 32767 || pose->y_cm < -32768 ||
        pose->y_cm > 32767 || pose->heading < 0 || pose->heading > 255) {
        return NS_ERR_ARG;
    }
    if (cap < node->cfg.budget_bytes) {
        return NS_ERR_SHORT;
    }
    node->map.now_tick = node->tick_index;
    if (node->observing != 0u) {
        err = ns_mapper_tick(&node->map, &node->mapper, (ns_mapper_kind_t)node->cfg.mapper,
                             beams, n_beams);
        if (err != NS_OK) {
            return err;
        }
    }
    hdr.flags = 0;
    hdr.version = NS_PROTOCOL_VERSION;
    hdr.sender_id = node->cfg.robot_id;
    hdr.seq = node->seq;
    hdr.pose_x_cm = (int16_t)pose->x_cm;
    hdr.pose_y_cm = (int16_t)pose->y_cm;
    hdr.pose_heading = (uint8_t)pose->heading;
    hdr.record_count = 0;
    pol.policy = node->cfg.dissemination;
    pol.refresh_every_ticks = node->cfg.refresh_every_ticks;
    pol.budget_bytes = node->cfg.budget_bytes;
    pol.answer_blocks_per_tick = node->cfg.digest.answer_blocks_per_tick;
    pol.entries_per_tick = node->cfg.digest.entries_per_tick;
    err = ns_pde_pack_tick(&node->map, &node->pde, &node->digest, &pol, &hdr, node->tick_index,
                           out, cap, out_len, &sent);
    if (err != NS_OK) {
        return err;
    }
    node->digest_entries_sent += sent.entries;
    node->answer_records_sent += sent.answers;
    node->seq = (uint16_t)(node->seq + 1u);
    node->tick_index++;
    node->map.now_tick = node->tick_index;
    return NS_OK;
}

/* Pass 1a: the codec's checks (records, digest section), which do not depend on the node:
 * made once per frame, however many nodes receive it (ns_frame_check_t). */
ns_err_t ns_frame_check(const uint8_t *buf, size_t len, ns_frame_check_t *chk)
{
    ns_record_t rec;
    if (chk == NULL) {
        return NS_ERR_ARG;
    }
    ns_mem_zero(chk, sizeof *chk);
    /* Decoder errors come first (in wire order), the map's own ranges after them (pass 1b,
     * from chk->tile_end): the same order as decoding the packet and then checking it
     * against the map. */
    chk->err = ns_decode_walk(buf, len, &chk->h, &chk->rd, &rec, &chk->tile_end);
    return chk->err;
}

/* Pass 1b: this map's checks of a frame the codec accepted (tile ids, digest entries in the
 * tree). */
static ns_err_t check_against_map(const ns_node_t *node, const ns_frame_check_t *chk)
{
    unsigned k;
    if (chk->tile_end > node->map.n_tiles) {
        return NS_ERR_RANGE;
    }
    for (k = 0; k < chk->rd.digest_count; k++) {
        ns_digest_entry_t e;
        ns_err_t err = ns_decode_digest_entry(&chk->rd, k, &e);
        if (err != NS_OK) {
            return err;
        }
        if (!ns_digest_contains(&node->digest, e.level, e.index)) {
            return NS_ERR_RANGE; /* a node outside this map's tree, like a tile outside it */
        }
    }
    return NS_OK;
}

/* The end of pass 2, after the records (merge error err): the sender heard, then the frame's
 * digest entries against the map as it is now. */
static ns_err_t hear_entries(ns_node_t *node, const ns_header_t *h, const ns_reader_t *checked,
                             ns_err_t err)
{
    unsigned k;
    if (err == NS_OK && node->cfg.dissemination == NS_DISSEM_DIGEST) {
        /* 0947: the tiles this sender asked for stop going first (asked again below). */
        ns_digest_heard_from(&node->digest, h->sender_id);
    }
    if (err != NS_OK || checked->digest_count == 0u) {
        return err;
    }
    node->digest_entries_received += checked->digest_count;
    if (node->cfg.dissemination != NS_DISSEM_DIGEST) {
        return NS_OK; /* a digest from a peer on another policy: counted, not answered */
    }
    /* Compared against the map as it is now, the frame's records merged. */
    err = ns_digest_refresh(&node->digest, &node->map);
    for (k = 0; k < checked->digest_count && err == NS_OK; k++) {
        ns_digest_entry_t e;
        err = ns_decode_digest_entry(checked, k, &e);
        if (err == NS_OK) {
            err = ns_digest_hear(&node->digest, &node->map, e.level, e.index, e.hash,
                                 h->sender_id);
        }
    }
    return err;
}

/* Pass 2 over a frame passes 1a and 1b accepted: join the records, then hear the entries. */
static ns_err_t apply_frame(ns_node_t *node, const ns_header_t *h, const ns_reader_t *checked)
{
    ns_reader_t rd;
    ns_record_t rec;
    ns_err_t err = NS_OK;
    /* The first pass made every check: this one only extracts (trusted), without the CRC. */
    ns_mem_copy(&rd, checked, sizeof rd);
    rd.pos = NS_HEADER_BYTES;
    rd.left = h->record_count;
    rd.trusted = 1;
    while (err == NS_OK && rd.left > 0u) {
        err = ns_decode_next(&rd, &rec);
        if (err == NS_OK) {
            err = ns_merge_record(&node->map, &rec);
        }
    }
    return hear_entries(node, h, checked, err);
}

#if NS_CFG_DECODED_RX
/* apply_frame over the frame's records decoded once for every receiver (decision 1010):
 * recs[0 .. h->record_count-1], in wire order, as the trusted pass decodes them. */
static ns_err_t apply_decoded(ns_node_t *node, const ns_header_t *h, const ns_reader_t *checked,
                              const ns_record_t *recs)
{
    ns_err_t err = NS_OK;
    unsigned k;
    for (k = 0; err == NS_OK && k < h->record_count; k++) {
        err = ns_merge_record(&node->map, &recs[k]);
    }
    return hear_entries(node, h, checked, err);
}
#endif

static ns_err_t count_verdict(ns_node_t *node, ns_err_t err)
{
    /* A misuse (NS_ERR_ARG) is the caller's fault, not a frame rejected: not counted. */
    if (err != NS_OK && err != NS_ERR_ARG && -(int)err > 0 && -(int)err < NS_REJECT_SLOTS) {
        node->rejected[-(int)err]++;
    }
    return err;
}

/* ns_node_on_checked and ns_node_on_decoded: the map's checks, then pass 2 over the
 * frame's records (decoded here, or recs when given), then the count. */
static ns_err_t receive(ns_node_t *node, const ns_frame_check_t *chk, const ns_record_t *recs)
{
    ns_err_t err;
    node->map.now_tick = node->tick_index;
    err = chk->err;
    if (err == NS_OK) {
        err = check_against_map(node, chk);
    }
    if (err == NS_OK) {
#if NS_CFG_DECODED_RX
        err = recs != NULL ? apply_decoded(node, &chk->h, &chk->rd, recs)
                           : apply_frame(node, &chk->h, &chk->rd);
#else
        (void)recs;
        err = apply_frame(node, &chk->h, &chk->rd);
#endif
    }
    return count_verdict(node, err);
}

ns_err_t ns_node_on_checked(ns_node_t *node, const ns_frame_check_t *chk)
{
    if (node == NULL || chk == NULL) {
        return NS_ERR_ARG;
    }
    return receive(node, chk, NULL);
}

#if NS_CFG_DECODED_RX
ns_err_t ns_node_on_decoded(ns_node_t *node, const ns_frame_check_t *chk,
                            const ns_record_t *recs, size_t n_recs)
{
    if (node == NULL || chk == NULL || (chk->err == NS_OK && n_recs != chk->h.record_count) ||
        (recs == NULL && n_recs > 0u)) {
        return NS_ERR_ARG;
    }
    return receive(node, chk, recs); /* recs NULL: no records, decoding none is the same */
}
#endif

ns_err_t ns_node_on_packet(ns_node_t *node, const uint8_t *buf, size_t len, uint32_t now_ms)
{
    ns_frame_check_t chk;
    (void)now_ms;
    if (node == NULL) {
        return NS_ERR_ARG;
    }
    ns_frame_check(buf, len, &chk); /* its verdict is chk.err */
    return ns_node_on_checked(node, &chk);
}

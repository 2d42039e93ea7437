#include "ns_auth.h"

#include "ns_codec.h"
#include "ns_crc.h"
#include "ns_internal.h"
#include "ns_sha256.h"

_Static_assert(NS_AUTH_TRAILER_BYTES == NS_AUTH_COUNTER_BYTES + NS_AUTH_TAG_BYTES,
               "the trailer is counter + tag");
_Static_assert(NS_AUTH_MIN_FRAME_BYTES == NS_PACKET_OVERHEAD_BYTES + NS_AUTH_TRAILER_BYTES,
               "an authenticated frame with no records");
_Static_assert(NS_AUTH_COUNTER_EPOCH_BITS + NS_AUTH_COUNTER_FRAME_BITS ==
                   8 * NS_AUTH_COUNTER_BYTES, "epoch and frame fill the counter");
_Static_assert(NS_AUTH_TAG_BYTES <= NS_SHA256_BYTES, "the tag is a truncated HMAC");

#define FLAGS_MASK ((uint8_t)NS_HEADER_CONTROL_FLAGS_MASK)

static uint64_t get_u48(const uint8_t *p)
{
    uint64_t v = 0;
    unsigned i;
    for (i = NS_AUTH_COUNTER_BYTES; i > 0u; i--) {
        v = v << 8 | p[i - 1u];
    }
    return v;
}

static void put_u48(uint8_t *p, uint64_t v)
{
    unsigned i;
    for (i = 0; i < NS_AUTH_COUNTER_BYTES; i++) {
        p[i] = (uint8_t)(v >> (8u * i));
    }
}

static ns_err_t put_crc(uint8_t *buf, size_t body_len)
{
    uint16_t crc = 0;
    ns_err_t err = ns_crc16(buf, body_len, &crc);
    buf[body_len] = (uint8_t)crc;
    buf[body_len + 1u] = (uint8_t)(crc >> 8);
    return err;
}

ns_err_t ns_auth_config_init(ns_auth_config_t *cfg, const uint8_t *key, const uint16_t *ids,
                             size_t n)
{
    size_t i;
    if (cfg == NULL || key == NULL || (ids == NULL && n > 0u) || n > NS_CFG_AUTH_MAX_ROSTER) {
        return NS_ERR_ARG;
    }
    for (i = 0; i < n; i++) {
        if (ids[i] == NS_SENDER_ID_RESERVED) {
            return NS_ERR_ARG;
        }
    }
    /* Insertion sort into cfg->ids (n is small and this runs once); a repeat is refused. */
    for (i = 0; i < n; i++) {
        size_t j = i;
        while (j > 0u && cfg->ids[j - 1u] > ids[i]) {
            cfg->ids[j] = cfg->ids[j - 1u];
            j--;
        }
        if (j > 0u && cfg->ids[j - 1u] == ids[i]) {
            return NS_ERR_ARG;
        }
        cfg->ids[j] = ids[i];
    }
    for (i = 0; i < NS_AUTH_KEY_BYTES; i++) {
        cfg->key[i] = key[i];
    }
    cfg->n = (uint32_t)n;
    return NS_OK;
}

/* Binary search of a sorted id list: the slot of id, or NS_ERR_UNKNOWN_SENDER. */
static ns_err_t find_slot(const uint16_t *ids, uint32_t n, uint16_t id, uint32_t *slot)
{
    uint32_t lo = 0, hi = n;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2u;
        if (ids[mid] < id) {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    if (lo < n && ids[lo] == id) {
        *slot = lo;
        return NS_OK;
    }
    return NS_ERR_UNKNOWN_SENDER;
}

ns_err_t ns_auth_roster_slot(const ns_auth_config_t *cfg, uint16_t id, uint32_t *slot)
{
    if (cfg == NULL || slot == NULL || cfg->n > NS_CFG_AUTH_MAX_ROSTER) {
        return NS_ERR_ARG;
    }
    return find_slot(cfg->ids, cfg->n, id, slot);
}

/* 1 when rp was made for cfg's roster (same ids in the same order). */
static int same_roster(const ns_auth_replay_t *rp, const ns_auth_config_t *cfg)
{
    uint32_t i;
    if (rp->n != cfg->n || cfg->n > NS_CFG_AUTH_MAX_ROSTER) {
        return 0;
    }
    for (i = 0; i < cfg->n; i++) {
        if (rp->ids[i] != cfg->ids[i]) {
            return 0;
        }
    }
    return 1;
}

ns_err_t ns_auth_counter(uint32_t epoch, uint32_t frame, uint64_t *out)
{
    if (out == NULL || (uint64_t)epoch >> NS_AUTH_COUNTER_EPOCH_BITS ||
        (uint64_t)frame >> NS_AUTH_COUNTER_FRAME_BITS) {
        return NS_ERR_ARG;
    }
    *out = (uint64_t)epoch << NS_AUTH_COUNTER_FRAME_BITS | frame;
    return NS_OK;
}

ns_err_t ns_auth_replay_init(ns_auth_replay_t *rp, const ns_auth_config_t *cfg)
{
    uint32_t i;
    if (rp == NULL || cfg == NULL || cfg->n > NS_CFG_AUTH_MAX_ROSTER) {
        return NS_ERR_ARG;
    }
    for (i = 0; i < cfg->n; i++) {
        rp->ids[i] = cfg->ids[i];
        rp->next[i] = 0;
    }
    rp->n = cfg->n;
    return NS_OK;
}

ns_err_t ns_auth_replay_accept(ns_auth_replay_t *rp, uint16_t sender, uint64_t counter)
{
    uint32_t slot = 0;
    if (rp == NULL || counter > NS_AUTH_COUNTER_MAX || rp->n > NS_CFG_AUTH_MAX_ROSTER ||
        find_slot(rp->ids, rp->n, sender, &slot) != NS_OK) {
        return NS_ERR_ARG;
    }
    /* After 2^48-1, next is 2^48: nothing more is accepted from that sender. */
    if (counter + 1u > rp->next[slot]) {
        rp->next[slot] = counter + 1u;
    }
    return NS_OK;
}

ns_err_t ns_auth_replay_export(const ns_auth_replay_t *rp, uint8_t *out, size_t cap,
                               size_t *len)
{
    uint32_t i;
    if (rp == NULL || out == NULL || len == NULL || rp->n > NS_CFG_AUTH_MAX_ROSTER) {
        return NS_ERR_ARG;
    }
    if (cap < (size_t)rp->n * NS_AUTH_REPLAY_ENTRY_BYTES) {
        return NS_ERR_SHORT;
    }
    for (i = 0; i < rp->n; i++) {
        uint8_t *e = out + (size_t)i * NS_AUTH_REPLAY_ENTRY_BYTES;
        uint64_t v = rp->next[i] > NS_AUTH_COUNTER_MAX ? NS_AUTH_COUNTER_MAX : rp->next[i];
        e[0] = (uint8_t)(rp->ids[i] & 0xFFu);
        e[1] = (uint8_t)(rp->ids[i] >> 8);
        put_u48(e + 2, v);
    }
    *len = (size_t)rp->n * NS_AUTH_REPLAY_ENTRY_BYTES;
    return NS_OK;
}

ns_err_t ns_auth_replay_import(ns_auth_replay_t *rp, const ns_auth_config_t *cfg,
                               const uint8_t *buf, size_t len)
{
    uint32_t i;
    if (rp == NULL || cfg == NULL || (buf == NULL && len > 0u) ||
        cfg->n > NS_CFG_AUTH_MAX_ROSTER || len != (size_t)cfg->n * NS_AUTH_REPLAY_ENTRY_BYTES) {
        return NS_ERR_ARG;
    }
    for (i = 0; i < cfg->n; i++) {
        const uint8_t *e = buf + (size_t)i * NS_AUTH_REPLAY_ENTRY_BYTES;
        if ((uint16_t)(e[0] | (uint16_t)e[1] << 8) != cfg->ids[i]) {
            return NS_ERR_ARG; /* saved under another roster: nothing is changed */
        }
    }
    for (i = 0; i < cfg->n; i++) {
        rp->ids[i] = cfg->ids[i];
        rp->next[i] = get_u48(buf + (size_t)i * NS_AUTH_REPLAY_ENTRY_BYTES + 2u);
    }
    rp->n = cfg->n;
    return NS_OK;
}

/* tag = first NS_AUTH_TAG_BYTES of HMAC-SHA-256(key, buf[0 .. len-1]). */
static ns_err_t compute_tag(const ns_auth_config_t *cfg, const uint8_t *buf, size_t len,
                            uint8_t *tag)
{
    uint8_t mac[NS_SHA256_BYTES];
    unsigned i;
    ns_err_t err = ns_hmac_sha256(cfg->key, NS_AUTH_KEY_BYTES, buf, len, mac);
    for (i = 0; i < NS_AUTH_TAG_BYTES; i++) {
        tag[i] = mac[i];
    }
    return err;
}

ns_err_t ns_auth_seal(const ns_auth_config_t *cfg, uint64_t counter, const uint8_t *plain,
                      size_t plain_len, uint8_t *out, size_t cap, size_t *out_len)
{
    size_t body, i;
    ns_err_t err;
    if (cfg == NULL || plain == NULL || out == NULL || out_len == NULL ||
        counter > NS_AUTH_COUNTER_MAX) {
        return NS_ERR_ARG;
    }
    if (plain_len < NS_PACKET_OVERHEAD_BYTES) {
        return NS_ERR_SHORT;
    }
    if (plain[0] & FLAGS_MASK & (uint8_t)~NS_DIGEST_FLAG) {
        return NS_ERR_ARG;
    }
    if (plain_len + NS_AUTH_TRAILER_BYTES > NS_LIMITS_MAX_FRAME_BYTES) {
        return NS_ERR_OVERSIZE;
    }
    if (cap < plain_len + NS_AUTH_TRAILER_BYTES) {
        return NS_ERR_SHORT;
    }
    body = plain_len - NS_CRC_BYTES;
    for (i = 0; i < body; i++) {
        out[i] = plain[i];
    }
    out[0] = (uint8_t)(out[0] | NS_AUTH_FLAG);
    put_u48(out + body, counter);
    body += NS_AUTH_COUNTER_BYTES;
    err = compute_tag(cfg, out, body, out + body);
    body += NS_AUTH_TAG_BYTES;
    if (err == NS_OK) {
        err = put_crc(out, body);
    }
    if (err == NS_OK) {
        *out_len = body + NS_CRC_BYTES;
    }
    return err;
}

ns_err_t ns_auth_open(const ns_auth_config_t *cfg, const ns_auth_replay_t *rp,
                      const uint8_t *buf, size_t len, uint8_t *plain, size_t cap,
                      size_t *plain_len, uint16_t *sender, uint64_t *counter)
{
    uint8_t tag[NS_AUTH_TAG_BYTES];
    uint16_t crc = 0;
    size_t end, tag_at, counter_at, i, n;
    uint8_t diff = 0, flags;
    uint16_t who;
    uint32_t slot = 0;
    uint64_t ctr;
    ns_err_t err;
    if (cfg == NULL || rp == NULL || (buf == NULL && len > 0u) || plain == NULL ||
        plain_len == NULL || sender == NULL || counter == NULL || !same_roster(rp, cfg)) {
        return NS_ERR_ARG;
    }
    if (len > NS_LIMITS_MAX_FRAME_BYTES) {
        return NS_ERR_OVERSIZE;
    }
    if (len < NS_PACKET_OVERHEAD_BYTES) {
        return NS_ERR_SHORT;
    }
    end = len - NS_CRC_BYTES;
    err = ns_crc16(buf, end, &crc);
    if (err != NS_OK) {
        return err;
    }
    if (crc != (uint16_t)(buf[end] | (uint16_t)buf[end + 1u] << 8)) {
        return NS_ERR_CRC;
    }
    if (buf[0] >> 4 != NS_PROTOCOL_VERSION) {
        return NS_ERR_BAD_VERSION;
    }
    flags = (uint8_t)(buf[0] & FLAGS_MASK);
    if (flags == 0u) {
        return NS_ERR_UNAUTHENTICATED;
    }
    if ((flags & (uint8_t)~(NS_AUTH_FLAG | NS_DIGEST_FLAG)) != 0u) {
        return NS_ERR_BAD_FLAGS;
    }
    if (len < NS_AUTH_MIN_FRAME_BYTES) {
        return NS_ERR_SHORT;
    }
    who = (uint16_t)(buf[NS_HEADER_SENDER_ID_OFFSET] |
                     (uint16_t)buf[NS_HEADER_SENDER_ID_OFFSET + 1] << 8);
    if (who == NS_SENDER_ID_RESERVED) {
        return NS_ERR_RANGE;
    }
    if (find_slot(cfg->ids, cfg->n, who, &slot) != NS_OK) {
        return NS_ERR_UNKNOWN_SENDER;
    }
    tag_at = end - NS_AUTH_TAG_BYTES;
    err = compute_tag(cfg, buf, tag_at, tag);
    if (err != NS_OK) {
        return err;
    }
    /* Constant time in the tag's content: no early exit on the first differing byte. */
    for (i = 0; i < NS_AUTH_TAG_BYTES; i++) {
        diff = (uint8_t)(diff | (tag[i] ^ buf[tag_at + i]));
    }
    if (diff != 0u) {
        return NS_ERR_BAD_TAG;
    }
    counter_at = tag_at - NS_AUTH_COUNTER_BYTES;
    ctr = get_u48(buf + counter_at);
    if (ctr < rp->next[slot]) { /* same roster as cfg: the slot is the sender's */
        return NS_ERR_REPLAY;
    }
    n = counter_at + NS_CRC_BYTES;
    if (cap < n) {
        return NS_ERR_SHORT;
    }
    for (i = 0; i < counter_at; i++) {
        plain[i] = buf[i];
    }
    plain[0] = (uint8_t)(plain[0] & (uint8_t)~NS_AUTH_FLAG); /* DIGEST stays: its section too */
    err = put_crc(plain, counter_at);
    if (err == NS_OK) {
        err = ns_decode_check(plain, n, NULL);
    }
    if (err != NS_OK) {
        return err;
    }
    *plain_len = n;
    *sender = who;
    *counter = ctr;
    return NS_OK;
}

ns_err_t ns_auth_on_packet(ns_node_t *node, const ns_auth_config_t *cfg, ns_auth_replay_t *rp,
                           const uint8_t *buf, size_t len, uint32_t now_ms)
{
    static uint8_t plain[NS_LIMITS_MAX_FRAME_BYTES]; /* static: the core has no malloc */
    size_t plain_len = 0;
    uint16_t who = 0;
    uint64_t ctr = 0;
    ns_err_t err;
    if (node == NULL || cfg == NULL || rp == NULL) {
        return NS_ERR_ARG;
    }
    err = ns_auth_open(cfg, rp, buf, len, plain, sizeof plain, &plain_len, &who, &ctr);
    if (err != NS_OK) {
        if (err != NS_ERR_ARG && -(int)err > 0 && -(int)err < NS_REJECT_SLOTS) {
            node->rejected[-(int)err]++;
        }
        return err;
    }
    /* The node re-checks the plain frame against its own map (tile ids) and counts that. */
    err = ns_node_on_packet(node, plain, plain_len, now_ms);
    if (err == NS_OK) {
        err = ns_auth_replay_accept(rp, who, ctr);
    }
    return err;
}

ns_err_t ns_plaus_clip_frame(const uint8_t *buf, size_t len, uint8_t occ_cap, uint8_t free_cap,
                             uint8_t *out, size_t cap, size_t *out_len)
{
    ns_header_t h;
    ns_reader_t rd;
    ns_record_t rec;
    ns_writer_t w;
    ns_err_t err;
    unsigned i;
    uint8_t digest;
    if (buf == NULL || out == NULL || out_len == NULL || occ_cap > NS_GEOMETRY_COUNTER_MAX ||
        free_cap > NS_GEOMETRY_COUNTER_MAX) {
        return NS_ERR_ARG;
    }
    /* Validate the whole frame first, so that nothing is written for a bad one. */
    err = ns_decode_check(buf, len, NULL);
    if (err != NS_OK) {
        return err;
    }
    err = ns_decode_open(buf, len, &h, &rd);
    digest = (uint8_t)(h.flags & NS_DIGEST_FLAG);
    h.flags = 0; /* ns_encode_digest sets DIGEST again with the section */
    if (err == NS_OK) {
        err = ns_encode_begin(&w, out, cap, &h);
    }
    while (err == NS_OK && rd.left > 0u) {
        err = ns_decode_next(&rd, &rec);
        for (i = 0; err == NS_OK && i < NS_BLOCK_CELLS; i++) {
            uint8_t occ = (uint8_t)(rec.cells[i] >> 4), fr = (uint8_t)(rec.cells[i] & 0x0Fu);
            /* A join-homomorphism: min(max(a, b), c) = max(min(a, c), min(b, c)). */
            rec.cells[i] = (uint8_t)((occ < occ_cap ? occ : occ_cap) << 4 |
                                     (fr < free_cap ? fr : free_cap));
        }
        if (err == NS_OK) {
            /* Clipping only lowers the cells' rank: the version stays a valid upper bound. */
            err = ns_encode_record(&w, rec.tile_id, rec.version, rec.fine, rec.quadrant,
                                   rec.refined, rec.cells, rec.cover);
        }
    }
    if (err == NS_OK) {
        err = ns_decode_close(&rd);
    }
    if (err == NS_OK && digest) {
        /* Hashes are not cells: the digest section is copied through byte for byte (the
         * decoder checked it; clipped records are never longer, so it still fits). */
        size_t bytes = NS_DIGEST_COUNT_BYTES + (size_t)rd.digest_count * NS_DIGEST_ENTRY_BYTES;
        if (w.cap - NS_CRC_BYTES < w.pos || w.cap - NS_CRC_BYTES - w.pos < bytes) {
            err = NS_ERR_SHORT;
        } else {
            ns_mem_copy(w.buf + w.pos, rd.buf + rd.digest_at - NS_DIGEST_COUNT_BYTES, bytes);
            w.buf[0] = (uint8_t)(w.buf[0] | NS_DIGEST_FLAG);
            w.pos += bytes;
            w.digest = 1;
        }
    }
    if (err == NS_OK) {
        err = ns_encode_finish(&w, out_len);
    }
    return err;
}

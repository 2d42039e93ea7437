/*
 * Authenticated frames (header flag AUTH, docs/auth.md): the twin of protocol/auth.py.
 *
 *   header (AUTH set) | records | counter (u48 LE) | tag (NS_AUTH_TAG_BYTES) | CRC-16
 *
 * tag = first NS_AUTH_TAG_BYTES of HMAC-SHA-256(key, every byte before the tag). The counter
 * is per sender and strictly increasing: boot epoch (from NVS, incremented once per boot) in
 * the high NS_AUTH_COUNTER_EPOCH_BITS, frames sent this boot in the low bits. No malloc: the
 * config, the replay state and every buffer belong to the caller.
 */
#ifndef NS_AUTH_H
#define NS_AUTH_H

#include "ns_common.h"
#include "ns_node.h"

#define NS_AUTH_COUNTER_MAX ((UINT64_C(1) << (8u * NS_AUTH_COUNTER_BYTES)) - 1u)
/* One entry of ns_auth_replay_export's form: u16 id, u48 next counter (decision 0812). */
#define NS_AUTH_REPLAY_ENTRY_BYTES (2u + NS_AUTH_COUNTER_BYTES)
/* ns_auth_replay_export's size for the largest roster this build holds. */
#define NS_AUTH_REPLAY_BYTES ((size_t)NS_CFG_AUTH_MAX_ROSTER * NS_AUTH_REPLAY_ENTRY_BYTES)

/* The swarm key and roster: ids[0 .. n-1], strictly ascending, at most NS_CFG_AUTH_MAX_ROSTER
 * (ns_config.h). Sized by the configuration, not by the 65535 possible sender ids. */
typedef struct {
    uint8_t key[NS_AUTH_KEY_BYTES];
    uint16_t ids[NS_CFG_AUTH_MAX_ROSTER];
    uint32_t n;
} ns_auth_config_t;

/* One slot per roster id: next[i] is the smallest counter still acceptable from ids[i]. */
typedef struct {
    uint16_t ids[NS_CFG_AUTH_MAX_ROSTER];
    uint64_t next[NS_CFG_AUTH_MAX_ROSTER];
    uint32_t n;
} ns_auth_replay_t;

/* Fill *cfg from a key (NS_AUTH_KEY_BYTES) and ids[0 .. n-1] (any order, each 0..65534, no
 * duplicates, n <= NS_CFG_AUTH_MAX_ROSTER); NS_ERR_ARG otherwise. The roster is stored sorted. */
NS_CHECK_RESULT ns_err_t ns_auth_config_init(ns_auth_config_t *cfg, const uint8_t *key,
                                             const uint16_t *ids, size_t n);

/* *slot = the index of id in the roster; NS_ERR_UNKNOWN_SENDER if it is not in it. */
NS_CHECK_RESULT ns_err_t ns_auth_roster_slot(const ns_auth_config_t *cfg, uint16_t id,
                                             uint32_t *slot);

/* *out = epoch << NS_AUTH_COUNTER_FRAME_BITS | frame; NS_ERR_ARG if either is too wide. */
NS_CHECK_RESULT ns_err_t ns_auth_counter(uint32_t epoch, uint32_t frame, uint64_t *out);

/* Start an empty replay state for cfg's roster. */
NS_CHECK_RESULT ns_err_t ns_auth_replay_init(ns_auth_replay_t *rp, const ns_auth_config_t *cfg);

/* Record that `counter` from `sender` was accepted (after the merge); NS_ERR_ARG for a sender
 * outside the roster or a counter above 2^48-1. */
NS_CHECK_RESULT ns_err_t ns_auth_replay_accept(ns_auth_replay_t *rp, uint16_t sender,
                                               uint64_t counter);

/* Persistent form (ReplayState.export_bytes): per roster id, ascending, u16 id then u48 next
 * counter (saturated), little-endian; *len = n * NS_AUTH_REPLAY_ENTRY_BYTES. NS_ERR_SHORT
 * when cap is smaller. */
NS_CHECK_RESULT ns_err_t ns_auth_replay_export(const ns_auth_replay_t *rp, uint8_t *out,
                                               size_t cap, size_t *len);

/* Restore from ns_auth_replay_export's bytes, which must hold exactly cfg's roster ids in
 * order (a state saved under another roster is NS_ERR_ARG). */
NS_CHECK_RESULT ns_err_t ns_auth_replay_import(ns_auth_replay_t *rp, const ns_auth_config_t *cfg,
                                               const uint8_t *buf, size_t len);

/*
 * Seal a plain frame (plain[0 .. plain_len-1], flags 0 or DIGEST, CRC included) with `counter`
 * into out[0 .. cap-1]; *out_len = plain_len + NS_AUTH_TRAILER_BYTES. NS_ERR_ARG for NULL, a
 * frame with a flag other than DIGEST, or a counter above 2^48-1; NS_ERR_SHORT when plain is shorter than
 * header + CRC or cap is too small; NS_ERR_OVERSIZE when the sealed frame exceeds the MTU.
 */
NS_CHECK_RESULT ns_err_t ns_auth_seal(const ns_auth_config_t *cfg, uint64_t counter,
                                      const uint8_t *plain, size_t plain_len, uint8_t *out,
                                      size_t cap, size_t *out_len);

/*
 * Check a received frame (buf[0 .. len-1], any bytes): the envelope in the order of
 * docs/auth.md (oversize, short, crc, bad_version, unauthenticated, bad_flags, short, range,
 * unknown_sender, bad_tag, replay), then write the plain equivalent (AUTH cleared, DIGEST
 * kept, no trailer, fresh CRC) into plain[0 .. cap-1] and check its records and digest
 * (ns_decode_check). On NS_OK, *plain_len, *sender and *counter are set. The replay state is
 * read, never changed; it must have been made for cfg's roster (NS_ERR_ARG otherwise).
 */
NS_CHECK_RESULT ns_err_t ns_auth_open(const ns_auth_config_t *cfg, const ns_auth_replay_t *rp,
                                      const uint8_t *buf, size_t len, uint8_t *plain,
                                      size_t cap, size_t *plain_len, uint16_t *sender,
                                      uint64_t *counter);

/*
 * A received frame for an authenticating node: ns_auth_open, then ns_node_on_packet on the
 * plain frame; on success the counter is accepted into *rp. On any rejection nothing changes
 * but node->rejected[-err] (the map, the replay state) and the reason is returned.
 */
NS_CHECK_RESULT ns_err_t ns_auth_on_packet(ns_node_t *node, const ns_auth_config_t *cfg,
                                           ns_auth_replay_t *rp, const uint8_t *buf,
                                           size_t len, uint32_t now_ms);

/*
 * Receive-side plausibility clip ([plausibility], docs/auth.md), the twin of
 * netsim_protocol.plausibility.clip_frame: a valid plain frame buf[0 .. len-1] with every carried
 * cell clipped nibble-wise (occ <= occ_cap, free <= free_cap, each 0..15), re-encoded
 * canonically into out[0 .. cap-1] (never longer than the input; out may not alias buf).
 * Apply it to the plain frame before ns_node_on_packet. An invalid frame returns the
 * decoder's reason and writes nothing; NS_ERR_ARG for NULL or a cap above 15.
 */
NS_CHECK_RESULT ns_err_t ns_plaus_clip_frame(const uint8_t *buf, size_t len, uint8_t occ_cap,
                                             uint8_t free_cap, uint8_t *out, size_t cap,
                                             size_t *out_len);

#endif /* NS_AUTH_H */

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

/* Sender ids 0..254 (255 is reserved on the wire). */
#define NS_AUTH_SENDERS 255u
#define NS_AUTH_COUNTER_MAX ((UINT64_C(1) << (8u * NS_AUTH_COUNTER_BYTES)) - 1u)
/* ns_auth_replay_export's size: 255 x 6 bytes. */
#define NS_AUTH_REPLAY_BYTES (NS_AUTH_SENDERS * NS_AUTH_COUNTER_BYTES)

typedef struct {
    uint8_t key[NS_AUTH_KEY_BYTES];
    uint8_t roster[32]; /* bit (id & 7) of byte id >> 3 set: id may send */
} ns_auth_config_t;

/* next[i]: the smallest counter still acceptable from sender i (0: anything). */
typedef struct {
    uint64_t next[NS_AUTH_SENDERS];
} ns_auth_replay_t;

/* Fill *cfg from a key (NS_AUTH_KEY_BYTES) and ids[0 .. n-1] (each 0..254). */
NS_CHECK_RESULT ns_err_t ns_auth_config_init(ns_auth_config_t *cfg, const uint8_t *key,
                                             const uint8_t *ids, size_t n);

/* *out = epoch << NS_AUTH_COUNTER_FRAME_BITS | frame; NS_ERR_ARG if either is too wide. */
NS_CHECK_RESULT ns_err_t ns_auth_counter(uint32_t epoch, uint32_t frame, uint64_t *out);

/* Start an empty replay state. */
NS_CHECK_RESULT ns_err_t ns_auth_replay_init(ns_auth_replay_t *rp);

/* Record that `counter` from `sender` was accepted (after the merge). */
NS_CHECK_RESULT ns_err_t ns_auth_replay_accept(ns_auth_replay_t *rp, uint8_t sender,
                                               uint64_t counter);

/* Persistent form: NS_AUTH_REPLAY_BYTES into out (entry i = next[i], u48 LE, saturated). */
NS_CHECK_RESULT ns_err_t ns_auth_replay_export(const ns_auth_replay_t *rp, uint8_t *out,
                                               size_t cap);

/* Restore from ns_auth_replay_export's bytes (len must be NS_AUTH_REPLAY_BYTES). */
NS_CHECK_RESULT ns_err_t ns_auth_replay_import(ns_auth_replay_t *rp, const uint8_t *buf,
                                               size_t len);

/*
 * Seal a plain frame (plain[0 .. plain_len-1], flags 0, CRC included) with `counter` into
 * out[0 .. cap-1]; *out_len = plain_len + NS_AUTH_TRAILER_BYTES. NS_ERR_ARG for NULL, a
 * frame with flags, or a counter above 2^48-1; NS_ERR_SHORT when plain is shorter than
 * header + CRC or cap is too small; NS_ERR_OVERSIZE when the sealed frame exceeds the MTU.
 */
NS_CHECK_RESULT ns_err_t ns_auth_seal(const ns_auth_config_t *cfg, uint64_t counter,
                                      const uint8_t *plain, size_t plain_len, uint8_t *out,
                                      size_t cap, size_t *out_len);

/*
 * Check a received frame (buf[0 .. len-1], any bytes): the envelope in the order of
 * docs/auth.md (oversize, short, crc, bad_version, unauthenticated, bad_flags, short, range,
 * unknown_sender, bad_tag, replay), then write the plain equivalent (flags 0, no trailer,
 * fresh CRC) into plain[0 .. cap-1] and check its records (ns_decode_check). On NS_OK,
 * *plain_len, *sender and *counter are set. The replay state is read, never changed.
 */
NS_CHECK_RESULT ns_err_t ns_auth_open(const ns_auth_config_t *cfg, const ns_auth_replay_t *rp,
                                      const uint8_t *buf, size_t len, uint8_t *plain,
                                      size_t cap, size_t *plain_len, uint8_t *sender,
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

/* libFuzzer target: arbitrary bytes into the authenticated decoder (ns_auth_open) under the
 * documented test key and roster {1, 2, 3, 7}. Besides "no crash, no out-of-bounds read"
 * (ASan/UBSan), it checks: an accepted frame's plain form passes the plain decoder, sealing
 * that plain form again with the same counter gives back exactly the input (so no frame is
 * accepted that the sealer would not have written), and after accepting it the same frame is
 * a replay, and the plausibility clip maps it to a valid frame. Inputs that the fuzzer builds with a correct tag are rare; the seed corpus
 * (make_corpus.py, auth/) holds valid sealed frames so mutations around them are explored. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ns_auth.h"
#include "ns_codec.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static uint8_t plain[NS_LIMITS_MAX_FRAME_BYTES];
static uint8_t again[NS_LIMITS_MAX_FRAME_BYTES];
static uint8_t sealed[NS_LIMITS_MAX_FRAME_BYTES];

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const uint16_t roster[] = {1, 2, 3, 7, 1000};
    uint8_t key[NS_AUTH_KEY_BYTES];
    uint16_t sender_only[1];
    ns_auth_config_t cfg, cfg_all;
    ns_auth_replay_t rp, rp_all;
    size_t i, n = 0, m = 0;
    uint16_t who = 0;
    uint64_t ctr = 0;
    ns_err_t err;
    for (i = 0; i < sizeof key; i++) {
        key[i] = (uint8_t)i;
    }
    /* The second use below needs a roster holding the input's sender, whatever it is (ids are
     * u16: no build holds every id), so it is that sender alone (none for the reserved id,
     * which is refused as range before the roster is looked at). */
    sender_only[0] = size >= 3u ? (uint16_t)(data[1] | (uint16_t)data[2] << 8) : 0u;
    if (ns_auth_config_init(&cfg, key, roster, sizeof roster / sizeof roster[0]) != NS_OK ||
        ns_auth_config_init(&cfg_all, key, sender_only,
                            sender_only[0] == NS_SENDER_ID_RESERVED ? 0u : 1u) != NS_OK ||
        ns_auth_replay_init(&rp, &cfg) != NS_OK || ns_auth_replay_init(&rp_all, &cfg_all) != NS_OK) {
        abort();
    }
    /* Second use of the input: as a plain frame, sealed here with a genuine tag, so that the
     * record checks behind the tag are explored too. Opening it must name exactly the plain
     * decoder's reason (or accept exactly what the plain decoder accepts). */
    if (size >= NS_PACKET_OVERHEAD_BYTES && (data[0] & 0x0Fu & (unsigned)~NS_DIGEST_FLAG) == 0u &&
        ns_auth_seal(&cfg_all, 42, data, size, sealed, sizeof sealed, &m) == NS_OK) {
        ns_err_t plain_err = ns_decode_check(data, size, NULL);
        err = ns_auth_open(&cfg_all, &rp_all, sealed, m, plain, sizeof plain, &n, &who, &ctr);
        /* The seal writes a fresh CRC, so a plain CRC fault is not comparable. */
        if (err == NS_ERR_CRC || err == NS_ERR_UNKNOWN_SENDER ||
            (plain_err != NS_ERR_CRC && err != plain_err)) {
            abort();
        }
    }
    err = ns_auth_open(&cfg, &rp, data, size, plain, sizeof plain, &n, &who, &ctr);
    if (err > 0 || err < NS_ERR_UNAUTHENTICATED) {
        abort(); /* only the spec's reasons */
    }
    if (err != NS_OK) {
        return 0;
    }
    if (ns_decode_check(plain, n, NULL) != NS_OK) {
        abort();
    }
    if (ns_auth_seal(&cfg, ctr, plain, n, again, sizeof again, &m) != NS_OK || m != size ||
        memcmp(again, data, size) != 0) {
        abort();
    }
    /* The plausibility clip takes every accepted plain frame: caps of 15 give it back byte
     * for byte, the default caps give a valid frame no longer than the input. */
    if (ns_plaus_clip_frame(plain, n, 15, 15, again, sizeof again, &m) != NS_OK || m != n ||
        memcmp(again, plain, n) != 0) {
        abort();
    }
    if (ns_plaus_clip_frame(plain, n, 3, 15, again, sizeof again, &m) != NS_OK || m > n ||
        ns_decode_check(again, m, NULL) != NS_OK) {
        abort();
    }
    if (ns_auth_replay_accept(&rp, who, ctr) != NS_OK ||
        ns_auth_open(&cfg, &rp, data, size, plain, sizeof plain, &n, &who, &ctr) !=
            NS_ERR_REPLAY) {
        abort();
    }
    return 0;
}

/* libFuzzer target: arbitrary bytes into the authenticated decoder (ns_auth_open) under the
 * documented test key and roster {1, 2, 3, 7}. Besides "no crash, no out-of-bounds read"
 * (ASan/UBSan), it checks: an accepted frame's plain form passes the plain decoder, sealing
 * that plain form again with the same counter gives back exactly the input (so no frame is
 * accepted that the sealer would not have written), and after accepting it the same frame is
 * a replay. Inputs that the fuzzer builds with a correct tag are rare; the seed corpus
 * (make_corpus.py, auth/) holds valid sealed frames so mutations around them are explored. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ns_auth.h"
#include "ns_codec.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static uint8_t plain[NS_LIMITS_MAX_FRAME_BYTES];
static uint8_t again[NS_LIMITS_MAX_FRAME_BYTES];

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const uint8_t roster[] = {1, 2, 3, 7};
    uint8_t key[NS_AUTH_KEY_BYTES];
    ns_auth_config_t cfg;
    ns_auth_replay_t rp;
    size_t i, n = 0, m = 0;
    uint8_t who = 0;
    uint64_t ctr = 0;
    ns_err_t err;
    for (i = 0; i < sizeof key; i++) {
        key[i] = (uint8_t)i;
    }
    if (ns_auth_config_init(&cfg, key, roster, sizeof roster) != NS_OK ||
        ns_auth_replay_init(&rp) != NS_OK) {
        abort();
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
    if (ns_auth_replay_accept(&rp, who, ctr) != NS_OK ||
        ns_auth_open(&cfg, &rp, data, size, plain, sizeof plain, &n, &who, &ctr) !=
            NS_ERR_REPLAY) {
        abort();
    }
    return 0;
}

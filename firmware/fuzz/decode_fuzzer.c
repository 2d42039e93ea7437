/* libFuzzer target: arbitrary bytes into the decoder. Invariants checked besides "no crash,
 * no out-of-bounds read" (ASan/UBSan): the whole-frame check and the record-by-record walk
 * agree, and every accepted frame re-encodes to exactly the same bytes (canonical form). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ns_codec.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static uint8_t again[NS_LIMITS_MAX_FRAME_BYTES];

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ns_header_t h;
    ns_reader_t rd;
    ns_record_t rec;
    ns_writer_t w;
    size_t len = 0;
    ns_err_t whole = ns_decode_check(data, size, NULL);
    ns_err_t err = ns_decode_open(data, size, &h, &rd);
    if (err == NS_OK) {
        if (ns_encode_begin(&w, again, sizeof again, &h) != NS_OK) {
            abort();
        }
    }
    while (err == NS_OK && rd.left > 0u) {
        err = ns_decode_next(&rd, &rec);
        if (err == NS_OK && ns_encode_record(&w, rec.tile_id, rec.version, rec.fine,
                                             rec.quadrant, rec.refined, rec.cells,
                                             rec.cover) != NS_OK) {
            abort(); /* an accepted record must be encodable */
        }
    }
    if (err == NS_OK) {
        err = ns_decode_close(&rd);
    }
    if (err == NS_OK && rd.digest_count > 0u) {
        /* The digest section re-encodes too (ns_encode_begin copied the DIGEST flag; the
         * writer ORs it in again). */
        static ns_digest_entry_t e[NS_DIGEST_MAX_ENTRIES];
        unsigned k;
        for (k = 0; k < rd.digest_count; k++) {
            if (ns_decode_digest_entry(&rd, k, &e[k]) != NS_OK) {
                abort();
            }
        }
        if (ns_encode_digest(&w, e, rd.digest_count) != NS_OK) {
            abort(); /* an accepted section must be encodable */
        }
    }
    if (err != whole) {
        abort();
    }
    if (err == NS_OK) {
        if (ns_encode_finish(&w, &len) != NS_OK || len != size || memcmp(again, data, size) != 0) {
            abort(); /* decode then encode must give back the same bytes */
        }
    }
    return 0;
}

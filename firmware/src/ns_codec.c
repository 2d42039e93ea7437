#include "ns_codec.h"

#include "ns_crc.h"
#include "ns_internal.h"

#define META_ENC_MASK 0x03u
#define META_FINE 0x04u
#define META_QUAD_SHIFT 3u
#define META_QUAD_MASK 0x18u
#define META_REFINED 0x20u
#define META_RESERVED 0xC0u
#define MAJ_FIXED_BYTES 9u /* majority byte + 8-byte exception bitmap */

void ns_block_majority(const uint8_t *cells, uint8_t *majority, unsigned *exceptions)
{
    /* Counts per value on the stack, zeroed a word at a time; the best is tracked as counts
     * grow: a value that reaches the best count wins the tie only if it is smaller, so the
     * result is the most frequent value with ties to the smallest. */
    union {
        uint32_t w[64];
        uint8_t b[256];
    } count;
    unsigned i;
    unsigned best = 0;
    unsigned best_n = 0;
    for (i = 0; i < 64u; i++) {
        count.w[i] = 0;
    }
    for (i = 0; i < NS_BLOCK_CELLS; i++) {
        unsigned v = cells[i];
        unsigned n = ++count.b[v];
        if (n > best_n || (n == best_n && v < best)) {
            best_n = n;
            best = v;
        }
    }
    *majority = (uint8_t)best;
    *exceptions = NS_BLOCK_CELLS - best_n;
}

/* Size of the RLE body over `cover` (non-empty): 1 + 2 * runs + cells. */
static size_t rle_bytes(uint64_t cover)
{
    unsigned runs = 0;
    unsigned i;
    int in_run = 0;
    for (i = 0; i < NS_BLOCK_CELLS; i++) {
        int bit = (int)((cover >> i) & 1u);
        if (bit && !in_run) {
            runs++;
        }
        in_run = bit;
    }
    return 1u + 2u * runs + ns_popcount64(cover);
}

/* The encoding of a whole block: MAJ when it is smaller than FULL (ties go to FULL). Sets
 * *maj to the majority value MAJ would carry and *body_bytes to the body's size. */
static uint8_t whole_block_encoding(const uint8_t *cells, uint8_t *maj, size_t *body_bytes)
{
    unsigned k;
    ns_block_majority(cells, maj, &k);
    if (MAJ_FIXED_BYTES + k < NS_BLOCK_CELLS) {
        *body_bytes = MAJ_FIXED_BYTES + k;
        return NS_ENC_MAJ;
    }
    *body_bytes = NS_BLOCK_CELLS;
    return NS_ENC_FULL;
}

ns_err_t ns_block_choose(const uint8_t *cells, uint64_t cover, uint8_t *enc, uint64_t *cover_out,
                         size_t *body_bytes)
{
    uint8_t m;
    size_t full_bytes;
    uint8_t full_enc;
    if (cells == NULL || enc == NULL || body_bytes == NULL || cover_out == NULL || cover == 0u) {
        return NS_ERR_ARG;
    }
    full_enc = whole_block_encoding(cells, &m, &full_bytes);
    if (cover != NS_MASK_ALL) {
        size_t r = rle_bytes(cover);
        if (r < full_bytes) {
            *enc = NS_ENC_RLE;
            *body_bytes = r;
            *cover_out = cover;
            return NS_OK;
        }
    }
    *enc = full_enc;
    *body_bytes = full_bytes;
    *cover_out = NS_MASK_ALL;
    return NS_OK;
}

ns_err_t ns_decode_open(const uint8_t *buf, size_t len, ns_header_t *hdr, ns_reader_t *rd)
{
    uint16_t crc;
    uint16_t want;
    if (hdr == NULL || rd == NULL || (buf == NULL && len > 0u)) {
        return NS_ERR_ARG;
    }
    if (len > NS_LIMITS_MAX_FRAME_BYTES) {
        return NS_ERR_OVERSIZE;
    }
    if (len < NS_HEADER_BYTES + NS_CRC_BYTES) {
        return NS_ERR_SHORT;
    }
    if (ns_crc16(buf, len - NS_CRC_BYTES, &crc) != NS_OK) {
        return NS_ERR_ARG;
    }
    want = ns_get_u16(buf + len - NS_CRC_BYTES);
    if (crc != want) {
        return NS_ERR_CRC;
    }
    hdr->flags = (uint8_t)(buf[0] & NS_HEADER_CONTROL_FLAGS_MASK);
    hdr->version = (uint8_t)(buf[0] >> NS_HEADER_CONTROL_VERSION_SHIFT);
    hdr->sender_id = ns_get_u16(buf + NS_HEADER_SENDER_ID_OFFSET);
    hdr->seq = ns_get_u16(buf + NS_HEADER_SEQ_OFFSET);
    /* Two's complement without implementation-defined conversions: (u ^ 0x8000) - 0x8000. */
    hdr->pose_x_cm =
        (int16_t)((int32_t)(ns_get_u16(buf + NS_HEADER_POSE_X_CM_OFFSET) ^ 0x8000u) - 0x8000);
    hdr->pose_y_cm =
        (int16_t)((int32_t)(ns_get_u16(buf + NS_HEADER_POSE_Y_CM_OFFSET) ^ 0x8000u) - 0x8000);
    hdr->pose_heading = buf[NS_HEADER_POSE_HEADING_OFFSET];
    hdr->record_count = buf[NS_HEADER_RECORD_COUNT_OFFSET];
    if (hdr->version != NS_PROTOCOL_VERSION) {
        return NS_ERR_BAD_VERSION;
    }
    if ((hdr->flags & ~(unsigned)NS_DIGEST_FLAG) != 0u) {
        return NS_ERR_BAD_FLAGS;
    }
    if (hdr->sender_id == NS_SENDER_ID_RESERVED) {
        return NS_ERR_RANGE;
    }
    rd->buf = buf;
    rd->pos = NS_HEADER_BYTES;
    rd->end = len - NS_CRC_BYTES;
    rd->left = hdr->record_count;
    rd->trusted = 0;
    rd->digest = (uint8_t)((hdr->flags & NS_DIGEST_FLAG) != 0u);
    rd->digest_count = 0;
    rd->digest_at = rd->pos;
    return NS_OK;
}

static ns_err_t decode_full(ns_reader_t *rd, ns_record_t *rec)
{
    uint8_t m;
    unsigned k;
    if (rd->end - rd->pos < NS_BLOCK_CELLS) {
        return NS_ERR_SHORT;
    }
    ns_mem_copy(rec->cells, rd->buf + rd->pos, NS_BLOCK_CELLS);
    rd->pos += NS_BLOCK_CELLS;
    rec->cover = NS_MASK_ALL;
    if (rd->trusted) {
        return NS_OK;
    }
    ns_block_majority(rec->cells, &m, &k);
    if (MAJ_FIXED_BYTES + k < NS_BLOCK_CELLS) {
        return NS_ERR_NON_CANONICAL; /* MAJ would have been smaller */
    }
    return NS_OK;
}

static ns_err_t decode_rle(ns_reader_t *rd, ns_record_t *rec)
{
    unsigned n_pairs;
    unsigned p;
    unsigned at = 0;
    unsigned i;
    uint64_t cover = 0;
    unsigned taken;
    const uint8_t *src;
    if (rd->end - rd->pos < 1u) {
        return NS_ERR_SHORT;
    }
    n_pairs = rd->buf[rd->pos];
    rd->pos += 1u;
    if (n_pairs == 0u) {
        return NS_ERR_NON_CANONICAL;
    }
    /* All pairs must be there before any is judged (the Python decoder's order). */
    if (rd->end - rd->pos < 2u * n_pairs) {
        return NS_ERR_SHORT;
    }
    for (p = 0; p < n_pairs; p++) {
        unsigned skip = rd->buf[rd->pos + 2u * p];
        unsigned take = rd->buf[rd->pos + 2u * p + 1u];
        if (take == 0u || (p > 0u && skip == 0u) || at + skip + take > NS_BLOCK_CELLS) {
            return NS_ERR_NON_CANONICAL;
        }
        at += skip;
        for (i = 0; i < take; i++) {
            cover |= (uint64_t)1u << (at + i);
        }
        at += take;
    }
    rd->pos += 2u * n_pairs;
    if (cover == NS_MASK_ALL) {
        return NS_ERR_NON_CANONICAL; /* a record covering every cell is FULL or MAJ */
    }
    taken = ns_popcount64(cover);
    if (rd->end - rd->pos < taken) {
        return NS_ERR_SHORT;
    }
    src = rd->buf + rd->pos;
    rd->pos += taken;
    for (i = 0; i < NS_BLOCK_CELLS; i++) {
        rec->cells[i] = ((cover >> i) & 1u) != 0u ? *src++ : 0u; /* uncovered cells read 0 */
    }
    rec->cover = cover;
    return NS_OK;
}

static ns_err_t decode_maj(ns_reader_t *rd, ns_record_t *rec)
{
    uint8_t m;
    uint64_t bitmap = 0;
    unsigned i;
    unsigned k;
    unsigned exc;
    uint8_t best;
    const uint8_t *src;
    if (rd->end - rd->pos < MAJ_FIXED_BYTES) {
        return NS_ERR_SHORT;
    }
    m = rd->buf[rd->pos];
    for (i = 0; i < 8u; i++) {
        bitmap |= (uint64_t)rd->buf[rd->pos + 1u + i] << (8u * i);
    }
    rd->pos += MAJ_FIXED_BYTES;
    k = ns_popcount64(bitmap);
    if (MAJ_FIXED_BYTES + k >= NS_BLOCK_CELLS) {
        return NS_ERR_NON_CANONICAL; /* FULL would have been no larger */
    }
    if (rd->end - rd->pos < k) {
        return NS_ERR_SHORT;
    }
    src = rd->buf + rd->pos;
    rd->pos += k;
    for (i = 0; i < k && !rd->trusted; i++) {
        if (src[i] == m) {
            return NS_ERR_NON_CANONICAL; /* an exception equal to the majority */
        }
    }
    for (i = 0; i < NS_BLOCK_CELLS; i++) {
        rec->cells[i] = (((bitmap >> i) & 1u) != 0u) ? *src++ : m;
    }
    rec->cover = NS_MASK_ALL;
    if (k < NS_BLOCK_CELLS / 2u || rd->trusted) {
        return NS_OK; /* m holds more than half the cells: nothing can rival it */
    }
    ns_block_majority(rec->cells, &best, &exc);
    if (best != m) {
        return NS_ERR_NON_CANONICAL; /* m is not the most frequent value (ties: smallest) */
    }
    return NS_OK;
}

ns_err_t ns_decode_next(ns_reader_t *rd, ns_record_t *rec)
{
    const uint8_t *h;
    uint8_t meta;
    ns_err_t err;
    unsigned i;
    unsigned rank = 0;
    if (rd == NULL || rec == NULL || rd->buf == NULL || rd->left == 0u || rd->pos > rd->end) {
        return NS_ERR_ARG;
    }
    rd->left--;
    if (rd->end - rd->pos < NS_RECORD_HEADER_BYTES) {
        return NS_ERR_SHORT;
    }
    h = rd->buf + rd->pos;
    rd->pos += NS_RECORD_HEADER_BYTES;
    meta = h[4];
    rec->tile_id = ns_get_u16(h);
    rec->version = ns_get_u16(h + 2);
    rec->enc = (uint8_t)(meta & META_ENC_MASK);
    rec->fine = (uint8_t)((meta & META_FINE) != 0u);
    rec->quadrant = (uint8_t)((meta & META_QUAD_MASK) >> META_QUAD_SHIFT);
    rec->refined = (uint8_t)((meta & META_REFINED) != 0u);
    rec->cover = 0; /* cells[] is written by the body decoder (all 64 of them) */
    if (rec->enc == 3u || (meta & META_RESERVED) != 0u || (rec->fine && !rec->refined) ||
        (!rec->fine && rec->quadrant != 0u) || rec->version > NS_VERSION_MAX_VALUE) {
        return NS_ERR_RANGE;
    }
    if (rec->enc == NS_ENC_FULL) {
        err = decode_full(rd, rec);
    } else if (rec->enc == NS_ENC_RLE) {
        err = decode_rle(rd, rec);
    } else {
        err = decode_maj(rd, rec);
    }
    if (err != NS_OK || rd->trusted) {
        return err;
    }
    for (i = 0; i < NS_BLOCK_CELLS; i++) {
        rank += ns_cell_rank(rec->cells[i]); /* uncovered cells are 0 */
    }
    if (rank > rec->version) {
        return NS_ERR_RANGE; /* a version below the record's own cells is a lie */
    }
    return NS_OK;
}

ns_err_t ns_decode_close(ns_reader_t *rd)
{
    size_t pos;
    unsigned n;
    unsigned i;
    uint32_t prev = 0;
    if (rd == NULL || rd->left != 0u) {
        return NS_ERR_ARG;
    }
    pos = rd->pos;
    if (rd->digest) {
        /* Same order as protocol/codec.py _read_digest. */
        if (pos >= rd->end) {
            return NS_ERR_SHORT;
        }
        n = rd->buf[pos];
        pos += NS_DIGEST_COUNT_BYTES;
        if (n == 0u) {
            return NS_ERR_NON_CANONICAL;
        }
        if (rd->end - pos < (size_t)n * NS_DIGEST_ENTRY_BYTES) {
            return NS_ERR_SHORT;
        }
        for (i = 0; i < n; i++) {
            const uint8_t *e = rd->buf + pos + (size_t)i * NS_DIGEST_ENTRY_BYTES;
            uint16_t index = ns_get_u16(e + 1);
            uint32_t key;
            if (e[0] > NS_DIGEST_MAX_LEVEL || (e[0] == NS_DIGEST_MAX_LEVEL && index != 0u)) {
                return NS_ERR_RANGE;
            }
            /* (level, index) as one number, +1 so that 0 means "no previous entry". */
            key = (((uint32_t)e[0] << 16) | index) + 1u;
            if (key <= prev) {
                return NS_ERR_NON_CANONICAL;
            }
            prev = key;
        }
        rd->digest_count = (uint8_t)n;
        rd->digest_at = pos;
        pos += (size_t)n * NS_DIGEST_ENTRY_BYTES;
    }
    return pos == rd->end ? NS_OK : NS_ERR_TRAILING;
}

ns_err_t ns_decode_digest_entry(const ns_reader_t *rd, unsigned i, ns_digest_entry_t *out)
{
    const uint8_t *e;
    if (rd == NULL || out == NULL || i >= rd->digest_count) {
        return NS_ERR_ARG;
    }
    e = rd->buf + rd->digest_at + (size_t)i * NS_DIGEST_ENTRY_BYTES;
    out->level = e[0];
    out->index = ns_get_u16(e + 1);
    out->hash = (uint32_t)ns_get_u16(e + 3) | ((uint32_t)ns_get_u16(e + 5) << 16);
    return NS_OK;
}

ns_err_t ns_decode_walk(const uint8_t *buf, size_t len, ns_header_t *hdr, ns_reader_t *rd,
                        ns_record_t *rec, uint32_t *tile_end)
{
    ns_err_t err;
    if (rec == NULL || tile_end == NULL) {
        return NS_ERR_ARG;
    }
    *tile_end = 0u;
    err = ns_decode_open(buf, len, hdr, rd);
    if (err != NS_OK) {
        return err;
    }
    while (rd->left > 0u) {
        err = ns_decode_next(rd, rec);
        if (err != NS_OK) {
            return err;
        }
        if ((uint32_t)rec->tile_id >= *tile_end) {
            *tile_end = (uint32_t)rec->tile_id + 1u;
        }
    }
    return ns_decode_close(rd);
}

ns_err_t ns_decode_check(const uint8_t *buf, size_t len, ns_header_t *hdr)
{
    ns_header_t h;
    ns_reader_t rd;
    ns_record_t rec;
    uint32_t tile_end; /* no map here: any tile id is in range */
    ns_err_t err = ns_decode_walk(buf, len, &h, &rd, &rec, &tile_end);
    if (err == NS_OK && hdr != NULL) {
        ns_mem_copy(hdr, &h, sizeof h); /* no struct copy: it can become a memcpy call */
    }
    return err;
}

ns_err_t ns_encode_begin(ns_writer_t *w, uint8_t *buf, size_t cap, const ns_header_t *hdr)
{
    uint16_t x;
    uint16_t y;
    if (w == NULL || buf == NULL || hdr == NULL || hdr->flags > 15u || hdr->version > 15u ||
        hdr->sender_id == NS_SENDER_ID_RESERVED) {
        return NS_ERR_ARG;
    }
    if (cap < NS_HEADER_BYTES + NS_CRC_BYTES) {
        return NS_ERR_SHORT;
    }
    if (cap > NS_LIMITS_MAX_FRAME_BYTES) {
        cap = NS_LIMITS_MAX_FRAME_BYTES;
    }
    /* Two's complement bit pattern of the signed fields, without relying on casts. */
    x = (uint16_t)((int32_t)hdr->pose_x_cm + (hdr->pose_x_cm < 0 ? 0x10000 : 0));
    y = (uint16_t)((int32_t)hdr->pose_y_cm + (hdr->pose_y_cm < 0 ? 0x10000 : 0));
    buf[0] = (uint8_t)(hdr->flags | (uint8_t)(hdr->version << NS_HEADER_CONTROL_VERSION_SHIFT));
    ns_put_u16(buf + NS_HEADER_SENDER_ID_OFFSET, hdr->sender_id);
    ns_put_u16(buf + NS_HEADER_SEQ_OFFSET, hdr->seq);
    ns_put_u16(buf + NS_HEADER_POSE_X_CM_OFFSET, x);
    ns_put_u16(buf + NS_HEADER_POSE_Y_CM_OFFSET, y);
    buf[NS_HEADER_POSE_HEADING_OFFSET] = hdr->pose_heading;
    buf[NS_HEADER_RECORD_COUNT_OFFSET] = 0;
    w->buf = buf;
    w->cap = cap;
    w->pos = NS_HEADER_BYTES;
    w->count = 0;
    w->digest = 0;
    return NS_OK;
}

ns_err_t ns_record_bytes(const uint8_t *cells, uint64_t cover, size_t *bytes)
{
    uint8_t enc;
    uint64_t c;
    size_t body;
    ns_err_t err;
    if (bytes == NULL) {
        return NS_ERR_ARG;
    }
    err = ns_block_choose(cells, cover, &enc, &c, &body);
    if (err == NS_OK) {
        *bytes = NS_RECORD_HEADER_BYTES + body;
    }
    return err;
}

ns_err_t ns_encode_record(ns_writer_t *w, uint16_t tile_id, uint16_t version, uint8_t fine,
                          uint8_t quadrant, uint8_t refined, const uint8_t *cells, uint64_t cover)
{
    uint8_t enc;
    uint8_t maj;
    size_t body;
    uint64_t carried;
    uint8_t *out;
    unsigned i;
    unsigned rank = 0;
    if (w == NULL || w->buf == NULL || cells == NULL || fine > 1u || refined > 1u ||
        quadrant > 3u || (fine && !refined) || (!fine && quadrant != 0u) ||
        version > NS_VERSION_MAX_VALUE || w->count >= NS_LIMITS_MAX_RECORDS || w->digest) {
        return NS_ERR_ARG;
    }
    if (cover == 0u) {
        return NS_ERR_ARG;
    }
    /* The record's cover decides the encoding: partial is RLE, full the smaller of FULL and
     * MAJ. Choosing between a delta and the full block is the packer's job. */
    carried = cover;
    maj = 0;
    if (cover == NS_MASK_ALL) {
        enc = whole_block_encoding(cells, &maj, &body);
    } else {
        enc = NS_ENC_RLE;
        body = rle_bytes(cover);
    }
    for (i = 0; i < NS_BLOCK_CELLS; i++) {
        if (((carried >> i) & 1u) != 0u) {
            rank += ns_cell_rank(cells[i]);
        }
    }
    if (rank > version) {
        return NS_ERR_ARG;
    }
    if (w->cap - NS_CRC_BYTES < w->pos || w->cap - NS_CRC_BYTES - w->pos <
                                              NS_RECORD_HEADER_BYTES + body) {
        return NS_ERR_SHORT;
    }
    out = w->buf + w->pos;
    ns_put_u16(out, tile_id);
    ns_put_u16(out + 2, version);
    out[4] = (uint8_t)(enc | (fine ? META_FINE : 0u) | (unsigned)(quadrant << META_QUAD_SHIFT) |
                       (refined ? META_REFINED : 0u));
    out += NS_RECORD_HEADER_BYTES;
    if (enc == NS_ENC_FULL) {
        ns_mem_copy(out, cells, NS_BLOCK_CELLS);
    } else if (enc == NS_ENC_MAJ) {
        uint8_t m = maj;
        uint64_t bitmap = 0;
        uint8_t *exc = out + MAJ_FIXED_BYTES;
        for (i = 0; i < NS_BLOCK_CELLS; i++) {
            if (cells[i] != m) {
                bitmap |= (uint64_t)1u << i;
                *exc++ = cells[i];
            }
        }
        out[0] = m;
        for (i = 0; i < 8u; i++) {
            out[1u + i] = (uint8_t)((bitmap >> (8u * i)) & 0xFFu);
        }
    } else {
        /* Pairs first, then the cells; runs are maximal so the pairs are unique. */
        uint8_t *pairs = out + 1;
        uint8_t *dst;
        unsigned n_pairs = 0;
        unsigned last_end = 0;
        i = 0;
        while (i < NS_BLOCK_CELLS) {
            unsigned start;
            if (((carried >> i) & 1u) == 0u) {
                i++;
                continue;
            }
            start = i;
            while (i < NS_BLOCK_CELLS && ((carried >> i) & 1u) != 0u) {
                i++;
            }
            pairs[2u * n_pairs] = (uint8_t)(start - last_end);
            pairs[2u * n_pairs + 1u] = (uint8_t)(i - start);
            n_pairs++;
            last_end = i;
        }
        out[0] = (uint8_t)n_pairs;
        dst = pairs + 2u * n_pairs;
        for (i = 0; i < NS_BLOCK_CELLS; i++) {
            if (((carried >> i) & 1u) != 0u) {
                *dst++ = cells[i];
            }
        }
    }
    w->pos += NS_RECORD_HEADER_BYTES + body;
    w->count++;
    return NS_OK;
}

ns_err_t ns_encode_digest(ns_writer_t *w, const ns_digest_entry_t *entries, size_t n)
{
    size_t i;
    size_t bytes;
    uint32_t prev = 0;
    uint8_t *out;
    if (w == NULL || w->buf == NULL || entries == NULL || n < 1u || n > NS_DIGEST_MAX_ENTRIES ||
        w->digest) {
        return NS_ERR_ARG;
    }
    for (i = 0; i < n; i++) {
        uint32_t key = (((uint32_t)entries[i].level << 16) | entries[i].index) + 1u;
        if (entries[i].level > NS_DIGEST_MAX_LEVEL ||
            (entries[i].level == NS_DIGEST_MAX_LEVEL && entries[i].index != 0u) || key <= prev) {
            return NS_ERR_ARG;
        }
        prev = key;
    }
    bytes = NS_DIGEST_COUNT_BYTES + n * NS_DIGEST_ENTRY_BYTES;
    if (w->cap - NS_CRC_BYTES < w->pos || w->cap - NS_CRC_BYTES - w->pos < bytes) {
        return NS_ERR_SHORT;
    }
    out = w->buf + w->pos;
    out[0] = (uint8_t)n;
    for (i = 0; i < n; i++) {
        uint8_t *e = out + NS_DIGEST_COUNT_BYTES + i * NS_DIGEST_ENTRY_BYTES;
        e[0] = entries[i].level;
        ns_put_u16(e + 1, entries[i].index);
        ns_put_u16(e + 3, (uint16_t)(entries[i].hash & 0xFFFFu));
        ns_put_u16(e + 5, (uint16_t)(entries[i].hash >> 16));
    }
    w->buf[0] = (uint8_t)(w->buf[0] | NS_DIGEST_FLAG);
    w->pos += bytes;
    w->digest = 1;
    return NS_OK;
}

ns_err_t ns_encode_finish(ns_writer_t *w, size_t *len)
{
    uint16_t crc;
    if (w == NULL || w->buf == NULL || len == NULL || w->pos + NS_CRC_BYTES > w->cap) {
        return NS_ERR_ARG;
    }
    w->buf[NS_HEADER_RECORD_COUNT_OFFSET] = (uint8_t)w->count;
    if (ns_crc16(w->buf, w->pos, &crc) != NS_OK) {
        return NS_ERR_ARG;
    }
    ns_put_u16(w->buf + w->pos, crc);
    *len = w->pos + NS_CRC_BYTES;
    return NS_OK;
}

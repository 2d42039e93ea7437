/*
 * Wire codec (wire v2): frame header, tile records, the three body encodings (FULL, RLE, MAJ)
 * and the digest section (flag DIGEST, decision 0810).
 *
 * Invariants (what callers may rely on):
 *  - decode never reads outside buf[0 .. len-1] and never writes outside the caller's structs;
 *  - decode rejects every frame the encoder would not produce, with the reason of the spec's
 *    [errors] table, and it never crashes on any input;
 *  - the encoder always picks the canonical body (docs/design-brief.md "Wire format").
 */
#ifndef NS_CODEC_H
#define NS_CODEC_H

#include "ns_common.h"

/* The 11-byte frame header, decoded. */
typedef struct {
    uint8_t flags;        /* low nibble of byte 0: 0 or NS_DIGEST_FLAG in a plain frame */
    uint8_t version;      /* high nibble of byte 0; NS_PROTOCOL_VERSION */
    uint16_t sender_id;   /* 0..NS_SENDER_ID_MAX (65534) */
    uint16_t seq;
    int16_t pose_x_cm;
    int16_t pose_y_cm;
    uint8_t pose_heading; /* 1/256 turn */
    uint8_t record_count;
} ns_header_t;

/* One tile record, decoded into a 64-cell block and the set of cells it carries. */
typedef struct {
    uint16_t tile_id;
    uint16_t version;
    uint8_t enc;      /* NS_ENC_FULL / RLE / MAJ */
    uint8_t fine;     /* 1: the block is quadrant `quadrant` of a refined tile's fine cells */
    uint8_t quadrant; /* 0..3, q = qy * 2 + qx */
    uint8_t refined;  /* the sender holds the tile refined */
    uint64_t cover;   /* bit i set: cells[i] is carried; cells not carried read 0 */
    uint8_t cells[NS_BLOCK_CELLS];
} ns_record_t;

/* One digest entry: node (level, index) of the sender's hash tree and its hash. */
typedef struct {
    uint8_t level;  /* 0..NS_DIGEST_MAX_LEVEL */
    uint16_t index; /* 0 at NS_DIGEST_MAX_LEVEL */
    uint32_t hash;
} ns_digest_entry_t;

/* Cursor over a frame that passed ns_decode_open. Owned by the caller; points into buf. */
typedef struct {
    const uint8_t *buf; /* the frame; the caller keeps it alive while the cursor is used */
    size_t pos;         /* next unread byte */
    size_t end;         /* index of the CRC trailer: records (and digest) must end here */
    uint16_t left;      /* records still to read */
    /* Set only by ns_merge_frame for its second pass over a frame that passed every check:
     * the canonical and rank checks are skipped (bounds checks never are). ns_decode_open
     * clears it; callers leave it alone. */
    uint8_t trusted;
    uint8_t digest;       /* the header's DIGEST flag: a digest section follows the records */
    uint8_t digest_count; /* entries, valid after ns_decode_close returned NS_OK */
    size_t digest_at;     /* offset of the first entry, valid likewise */
} ns_reader_t;

/* Writer of one frame into a caller-provided buffer. */
typedef struct {
    uint8_t *buf;
    size_t cap; /* buffer size; the CRC's 2 bytes are reserved from it */
    size_t pos;
    uint16_t count;
    uint8_t digest; /* 1 once a digest section was appended: no record may follow it */
} ns_writer_t;

/*
 * Check a frame's length, CRC, version, flags and sender, decode its header into *hdr and
 * position *rd on the first record. buf[0 .. len-1] is read only; len may be anything.
 * Returns NS_ERR_OVERSIZE, NS_ERR_SHORT, NS_ERR_CRC, NS_ERR_BAD_VERSION, NS_ERR_BAD_FLAGS or
 * NS_ERR_RANGE (sender 65535) for a bad frame; NS_ERR_ARG for NULL arguments.
 */
NS_CHECK_RESULT ns_err_t ns_decode_open(const uint8_t *buf, size_t len, ns_header_t *hdr,
                                        ns_reader_t *rd);

/*
 * Decode the next record into *rec (all of it on NS_OK; unspecified on an error). Reads only
 * before the trailer.
 * Returns NS_ERR_SHORT, NS_ERR_RANGE or NS_ERR_NON_CANONICAL for a bad record, and
 * NS_ERR_ARG for NULL or when no record is left (a caller bug).
 */
NS_CHECK_RESULT ns_err_t ns_decode_next(ns_reader_t *rd, ns_record_t *rec);

/*
 * After the last record: with the DIGEST flag, check the digest section (count byte and its
 * entries: NS_ERR_SHORT, NS_ERR_NON_CANONICAL for 0 entries or entries not strictly
 * increasing by (level, index), NS_ERR_RANGE for a level above NS_DIGEST_MAX_LEVEL or an index
 * != 0 at it, per entry in wire order, range before order) and record where its entries are
 * (rd->digest_count, rd->digest_at); then NS_ERR_TRAILING if bytes remain before the CRC.
 * NS_ERR_ARG for NULL or records left (a caller bug).
 */
NS_CHECK_RESULT ns_err_t ns_decode_close(ns_reader_t *rd);

/*
 * Entry i (0 .. rd->digest_count-1) of a frame whose ns_decode_close returned NS_OK, into
 * *out. NS_ERR_ARG for NULL or i out of range.
 */
NS_CHECK_RESULT ns_err_t ns_decode_digest_entry(const ns_reader_t *rd, unsigned i,
                                                ns_digest_entry_t *out);

/*
 * The record walk of a frame's checking pass: ns_decode_open, every record through
 * ns_decode_next into *rec (the caller's scratch record), then ns_decode_close; returns the
 * first error, in wire order. *tile_end is set to one past the largest record tile id (0
 * for a frame without records), so that a caller checks a map's own range (tile_end >
 * n_tiles) after the codec's errors, and can do so before it knows which map: the node's
 * frame check is made once for every receiver. *rd is left after ns_decode_close, so it still
 * locates the digest entries. ns_decode_check, ns_merge_frame and ns_frame_check all walk
 * with it (decision 0860).
 */
NS_CHECK_RESULT ns_err_t ns_decode_walk(const uint8_t *buf, size_t len, ns_header_t *hdr,
                                        ns_reader_t *rd, ns_record_t *rec, uint32_t *tile_end);

/*
 * Validate a whole frame (header, every record, the digest section, trailing bytes) without
 * keeping the records. hdr may be NULL. Returns the first error found, in wire order.
 */
NS_CHECK_RESULT ns_err_t ns_decode_check(const uint8_t *buf, size_t len, ns_header_t *hdr);

/*
 * The canonical encoding of a block: cells[0..63] (read only) and the set `cover` of cells
 * to carry (non-zero). A full cover gives FULL or MAJ, whichever is smaller (tie: FULL); a
 * partial cover gives RLE when it is strictly smaller than the full block, else the full
 * block. *enc and *body_bytes receive the choice. NS_ERR_ARG for NULL or cover == 0.
 */
NS_CHECK_RESULT ns_err_t ns_block_choose(const uint8_t *cells, uint64_t cover, uint8_t *enc,
                                         uint64_t *cover_out, size_t *body_bytes);

/*
 * Start a frame in buf[0 .. cap-1] (caller-owned, cap >= header + CRC) with *hdr's fields
 * (record_count is ignored and written by ns_encode_finish). NS_ERR_SHORT if cap is too small,
 * NS_ERR_ARG for NULL, flags/version > 15 or sender 65535. Pass flags 0: ns_encode_digest sets
 * DIGEST (a DIGEST flag without a section would be a frame the decoder refuses).
 */
NS_CHECK_RESULT ns_err_t ns_encode_begin(ns_writer_t *w, uint8_t *buf, size_t cap,
                                         const ns_header_t *hdr);

/*
 * Bytes of the record the packer sends for this block and changed set: record header plus
 * the body ns_block_choose picks.
 */
NS_CHECK_RESULT ns_err_t ns_record_bytes(const uint8_t *cells, uint64_t cover, size_t *bytes);

/*
 * Append one record carrying cells[i] for every bit i of cover (non-zero): a partial cover is
 * sent as RLE, a full one as the smaller of FULL and MAJ (tie: FULL), as protocol/records.py.
 * meta: fine (0/1), quadrant (0..3, 0 unless fine), refined (0/1, 1 when fine).
 * NS_ERR_SHORT if it does not fit before the CRC (the writer is unchanged), NS_ERR_ARG for
 * bad fields, cover == 0, more than max_records records, or a version below the cells' rank.
 */
NS_CHECK_RESULT ns_err_t ns_encode_record(ns_writer_t *w, uint16_t tile_id, uint16_t version,
                                          uint8_t fine, uint8_t quadrant, uint8_t refined,
                                          const uint8_t *cells, uint64_t cover);

/*
 * Append the digest section after the last record: entries[0 .. n-1] (read only), n in
 * 1..NS_DIGEST_MAX_ENTRIES, strictly increasing by (level, index), each level <=
 * NS_DIGEST_MAX_LEVEL with index 0 at that level; sets the DIGEST flag. Call at most once,
 * after every ns_encode_record (a record after it is NS_ERR_ARG). NS_ERR_SHORT if the
 * section does not fit before the CRC (the writer is unchanged), NS_ERR_ARG for bad entries.
 */
NS_CHECK_RESULT ns_err_t ns_encode_digest(ns_writer_t *w, const ns_digest_entry_t *entries,
                                          size_t n);

/* Write record_count and the CRC trailer; *len receives the frame length. */
NS_CHECK_RESULT ns_err_t ns_encode_finish(ns_writer_t *w, size_t *len);

#endif /* NS_CODEC_H */

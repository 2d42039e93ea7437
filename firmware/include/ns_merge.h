/*
 * SCC merge: the join of one decoded record into a map. Cell-wise nibble max, refinement
 * grow-only; the record's version is checked by the decoder and never decides anything here.
 * Merging never lowers a cell, never removes a tile from R, never lowers a tile's rank.
 */
#ifndef NS_MERGE_H
#define NS_MERGE_H

#include "ns_codec.h"
#include "ns_map.h"

/*
 * Join *rec (read only, as produced by ns_decode_next) into *map; cells that change set
 * their change-mask bits. NS_ERR_ARG for NULL; NS_ERR_RANGE for a tile id outside the map or
 * a quadrant above 3 (the record's fields, as a frame carried them). Nothing changes then.
 */
NS_CHECK_RESULT ns_err_t ns_merge_record(ns_map_t *map, const ns_record_t *rec);

/*
 * Validate a whole frame for this map (decoder checks plus every tile id < the map's tile
 * count) and only then join all its records. A rejected frame changes nothing; the error is
 * the first one in wire order. hdr (may be NULL) receives the header.
 */
NS_CHECK_RESULT ns_err_t ns_merge_frame(ns_map_t *map, const uint8_t *buf, size_t len, ns_header_t *hdr);

#endif /* NS_MERGE_H */

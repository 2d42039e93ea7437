#include "ns_binding.h"

#include "ns_map_internal.h"

ns_err_t ns_bind_export(const ns_node_t *node, uint8_t *coarse, size_t coarse_cap,
                        uint8_t *fine, size_t fine_cap, uint16_t *fine_tiles,
                        size_t fine_tiles_cap, uint32_t *n_stored, uint8_t *refined,
                        size_t refined_cap)
{
    const ns_map_t *m;
    uint32_t t;
    unsigned k = 0;
    if (node == NULL || coarse == NULL || fine == NULL || fine_tiles == NULL ||
        n_stored == NULL || refined == NULL) {
        return NS_ERR_ARG;
    }
    m = &node->map;
    if (coarse_cap < (size_t)m->n_tiles * NS_TILE_CELLS ||
        fine_cap < (size_t)NS_CFG_REFINE_SLOTS * NS_FINE_CELLS ||
        fine_tiles_cap < NS_CFG_REFINE_SLOTS || refined_cap < (m->n_tiles + 7u) / 8u) {
        return NS_ERR_SHORT;
    }
    for (t = 0; t < m->n_tiles; t++) {
        unsigned s = m->tile_slot[t];
        if (ns_map_coarse_view(m, t, coarse + (size_t)t * NS_TILE_CELLS) != NS_OK) {
            return NS_ERR_ARG;
        }
        if (s != NS_NO_SLOT) {
            unsigned q;
            unsigned i;
            for (q = 0; q < 4u; q++) {
                for (i = 0; i < NS_BLOCK_CELLS; i++) {
                    fine[(size_t)k * NS_FINE_CELLS + q * 64u + i] =
                        m->fine[s][nsi_fine_index(q, i)];
                }
            }
            fine_tiles[k++] = (uint16_t)t;
        }
    }
    *n_stored = k;
    for (t = 0; t < (m->n_tiles + 7u) / 8u; t++) {
        refined[t] = m->refined[t];
    }
    return NS_OK;
}

ns_err_t ns_bind_decode(const uint8_t *buf, size_t len, ns_header_t *hdr, ns_record_t *recs,
                        size_t cap, size_t *n, ns_digest_entry_t *digest, size_t digest_cap,
                        size_t *n_digest)
{
    ns_reader_t rd;
    ns_record_t scratch;
    size_t i = 0;
    ns_err_t err;
    if (hdr == NULL || n == NULL || (recs == NULL && cap > 0u) || n_digest == NULL ||
        (digest == NULL && digest_cap > 0u)) {
        return NS_ERR_ARG;
    }
    *n = 0;
    *n_digest = 0;
    err = ns_decode_open(buf, len, hdr, &rd);
    while (err == NS_OK && rd.left > 0u) {
        err = ns_decode_next(&rd, i < cap ? &recs[i] : &scratch);
        i++;
    }
    if (err == NS_OK) {
        err = ns_decode_close(&rd);
    }
    if (err == NS_OK) {
        size_t k;
        for (k = 0; err == NS_OK && k < rd.digest_count && k < digest_cap; k++) {
            err = ns_decode_digest_entry(&rd, (unsigned)k, &digest[k]);
        }
        *n = i;
        *n_digest = rd.digest_count;
    }
    return err;
}

ns_err_t ns_bind_encode(const ns_header_t *hdr, const ns_record_t *recs, size_t n,
                        const ns_digest_entry_t *digest, size_t n_digest, uint8_t *out,
                        size_t cap, size_t *len)
{
    ns_writer_t w;
    size_t i;
    ns_err_t err;
    if (recs == NULL && n > 0u) {
        return NS_ERR_ARG;
    }
    err = ns_encode_begin(&w, out, cap, hdr);
    for (i = 0; err == NS_OK && i < n; i++) {
        err = ns_encode_record(&w, recs[i].tile_id, recs[i].version, recs[i].fine,
                               recs[i].quadrant, recs[i].refined, recs[i].cells, recs[i].cover);
    }
    if (err == NS_OK && n_digest > 0u) {
        err = ns_encode_digest(&w, digest, n_digest);
    }
    if (err == NS_OK) {
        err = ns_encode_finish(&w, len);
    }
    return err;
}

#if NS_CFG_DECODED_RX
/* The records of a frame ns_frame_check accepted, into recs[0 .. record_count-1]: the
 * trusted walk ns_node.c's apply_frame makes (the cursor after the header, no CRC again). */
static ns_err_t decode_records(const ns_frame_check_t *chk, ns_record_t *recs)
{
    ns_reader_t rd;
    unsigned k;
    ns_mem_copy(&rd, &chk->rd, sizeof rd);
    rd.pos = NS_HEADER_BYTES;
    rd.left = chk->h.record_count;
    rd.trusted = 1;
    for (k = 0; k < chk->h.record_count; k++) {
        ns_err_t err = ns_decode_next(&rd, &recs[k]);
        if (err != NS_OK) {
            return err;
        }
    }
    return NS_OK;
}
#endif

ns_err_t ns_bind_deliver(ns_robot_t *const *robots, size_t n_robots, const uint8_t *buf,
                         size_t len, uint32_t now_ms, const uint32_t *receivers,
                         const uint8_t *outcomes, size_t n_rx)
{
    ns_frame_check_t chk;
    int checked = 0;
    size_t i;
#if NS_CFG_DECODED_RX
    /* The frame's records, decoded once for every receiver (decision 1010): as each
     * receiver's trusted pass would decode them. n_recs stays SIZE_MAX when the frame was
     * refused (every receiver then counts the codec's verdict, as before). */
    ns_record_t recs[NS_LIMITS_MAX_RECORDS];
    size_t n_recs = SIZE_MAX;
#endif
    if ((robots == NULL && n_robots > 0u) ||
        ((receivers == NULL || outcomes == NULL) && n_rx > 0u)) {
        return NS_ERR_ARG;
    }
    for (i = 0; i < n_rx; i++) {
        if (receivers[i] >= n_robots) {
            return NS_ERR_ARG; /* before any robot changed */
        }
    }
    for (i = 0; i < n_rx; i++) {
        ns_robot_t *r;
        ns_err_t err;
        if (outcomes[i] != 0u) {
            continue;
        }
        r = robots[receivers[i]];
        if (r == NULL) {
            continue;
        }
        if (!checked) {
            ns_frame_check(buf, len, &chk); /* its verdict is chk.err */
            checked = 1;
#if NS_CFG_DECODED_RX
            if (chk.err == NS_OK && decode_records(&chk, recs) == NS_OK) {
                n_recs = chk.h.record_count;
            }
#endif
        }
#if NS_CFG_DECODED_RX
        if (n_recs != SIZE_MAX) {
            err = ns_robot_on_decoded(r, &chk, recs, n_recs, now_ms);
        } else {
            err = ns_robot_on_checked(r, &chk, now_ms);
        }
#else
        err = ns_robot_on_checked(r, &chk, now_ms);
#endif
        if (err == NS_ERR_ARG) {
            return err; /* a robot without a node: the caller's mistake */
        }
    }
    return NS_OK;
}

ns_err_t ns_bind_take_views(ns_node_t *node, uint16_t *tiles, size_t cap, size_t *n,
                            uint8_t *views)
{
    ns_err_t err;
    if (views == NULL && cap > 0u) {
        return NS_ERR_ARG;
    }
    err = ns_node_take_changed(node, tiles, cap, n);
    if (err == NS_OK) {
        err = ns_node_coarse_views(node, tiles, *n, views);
    }
    return err;
}

/* netsim_protocol.fixed.from_float, the same IEEE operations in the same order: |x| * 65536
 * (exact), saturated beyond 2^31, else (scaled + 0.5) truncated, the sign put back, clamped
 * to int32. 0 for NaN (*nan set: from_float raises there). */
static int32_t q16_of_double(double real, int *nan)
{
    double scaled;
    int64_t mag;
    if (real != real) {
        *nan = 1;
        return 0;
    }
    scaled = (real < 0.0 ? -real : real) * 65536.0;
    if (scaled > 2147483648.0) {
        return real > 0.0 ? INT32_MAX : INT32_MIN;
    }
    mag = (int64_t)(scaled + 0.5);
    if (!(real >= 0.0)) {
        mag = -mag;
    }
    if (mag > INT32_MAX) {
        return INT32_MAX;
    }
    return mag < INT32_MIN ? INT32_MIN : (int32_t)mag;
}

ns_err_t ns_bind_tick(ns_robot_t *robot, ns_bind_tick_io_t *io, uint32_t now_ms,
                      double d_left_m, double d_right_m, double gyro_rad, int from_acc,
                      double bias_rad_s, double dt_s, const int32_t *ranges_cm_q,
                      const int32_t *ranges_mm, const int32_t *ranges_m, const uint8_t *hits,
                      const int32_t *pose_override_q, uint8_t *mask_out)
{
    int nan = 0;
    int32_t dl_q;
    int32_t dr_q;
    int32_t gyro_q;
    int32_t v_q = 0;
    int32_t w_q = 0;
    uint64_t before;
    ns_err_t err;
    if (robot == NULL || io == NULL || io->cmd_out == NULL ||
        (from_acc && (io->odo_acc == NULL || io->gyro_acc == NULL))) {
        return NS_ERR_ARG;
    }
    if (from_acc) {
        d_left_m = io->odo_acc[0];
        d_right_m = io->odo_acc[1];
        gyro_rad = io->gyro_acc[0] - bias_rad_s * dt_s; /* GyroCalibration.correct */
    }
    /* d * 100 and gyro * CRAD_PER_RAD (100), each one rounding, as the Python products. */
    dl_q = q16_of_double(d_left_m * 100.0, &nan);
    dr_q = q16_of_double(d_right_m * 100.0, &nan);
    gyro_q = q16_of_double(gyro_rad * 100.0, &nan);
    if (nan) {
        return NS_ERR_ARG; /* before anything changed: the caller names the input */
    }
    if (from_acc) {
        io->odo_acc[0] = 0.0; /* the world's reads zero what they took */
        io->odo_acc[1] = 0.0;
        io->gyro_acc[0] = 0.0;
    }
    before = robot->ekf.cycles_used;
    err = ns_robot_tick(robot, now_ms, dl_q, dr_q, gyro_q, ranges_cm_q, ranges_mm, ranges_m,
                        hits, pose_override_q, io->out, io->cap, &io->out_len, &v_q, &w_q);
    if (err != NS_OK) {
        return err;
    }
    io->cmd_out[0] = (double)v_q / 65536.0; /* exact: fixed.to_float */
    io->cmd_out[1] = (double)w_q / 65536.0;
    if (mask_out != NULL) {
        size_t k;
        for (k = 0; k < robot->cfg.n_beams; k++) {
            mask_out[k] = robot->masked[k];
        }
    }
    io->cycles_delta = (int64_t)(robot->ekf.cycles_used - before) +
                       io->cycles_per_beam * (int64_t)robot->n_beams_out + io->base_cycles;
    return NS_OK;
}

ns_err_t ns_bind_q16(const double *in, size_t n, int32_t *out)
{
    size_t k;
    if ((in == NULL || out == NULL) && n > 0u) {
        return NS_ERR_ARG;
    }
    for (k = 0; k < n; k++) {
        int nan = 0;
        int32_t v = q16_of_double(in[k], &nan);
        if (nan) {
            return NS_ERR_ARG;
        }
        out[k] = v;
    }
    return NS_OK;
}

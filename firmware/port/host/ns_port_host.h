/*
 * Host port: the clock and radio hooks the tests and the simulator drive by hand. The core
 * never calls these; a host main loop (or a test) reads the clock, calls ns_node_tick and
 * hands the frame to the radio hook, exactly as port/esp_idf does with esp_timer and ESP-NOW.
 */
#ifndef NS_PORT_HOST_H
#define NS_PORT_HOST_H

#include "ns_node.h"

/* Called with each frame the node sends; buf is valid only during the call. */
typedef void (*ns_host_send_fn)(void *user, const uint8_t *buf, size_t len);

typedef struct {
    uint32_t now_ms;       /* the manual clock: the test advances it */
    ns_host_send_fn send;  /* the radio hook; may be NULL (frames are dropped) */
    void *user;
    uint8_t tx[NS_CFG_MAX_FRAME_BYTES];
    size_t tx_len;
} ns_host_port_t;

/* Reset the port: clock 0, the given radio hook. NS_ERR_ARG for NULL port. */
NS_CHECK_RESULT ns_err_t ns_host_port_init(ns_host_port_t *port, ns_host_send_fn send, void *user);

/* Advance the clock by dt_ms (no wrap check: u32 ms wraps after 49 days, as esp_timer's). */
NS_CHECK_RESULT ns_err_t ns_host_advance(ns_host_port_t *port, uint32_t dt_ms);

/* Run one tick of node at the port's clock and pass the frame to the send hook. */
NS_CHECK_RESULT ns_err_t ns_host_tick(ns_host_port_t *port, ns_node_t *node, const ns_pose_t *pose,
                             const ns_beam_t *beams, size_t n_beams);

/* Deliver a received frame to node at the port's clock (the radio's receive callback). */
NS_CHECK_RESULT ns_err_t ns_host_receive(ns_host_port_t *port, ns_node_t *node, const uint8_t *buf,
                                size_t len);

#endif /* NS_PORT_HOST_H */

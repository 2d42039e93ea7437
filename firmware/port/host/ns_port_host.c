#include "ns_port_host.h"

ns_err_t ns_host_port_init(ns_host_port_t *port, ns_host_send_fn send, void *user)
{
    if (port == NULL) {
        return NS_ERR_ARG;
    }
    port->now_ms = 0;
    port->send = send;
    port->user = user;
    port->tx_len = 0;
    return NS_OK;
}

ns_err_t ns_host_advance(ns_host_port_t *port, uint32_t dt_ms)
{
    if (port == NULL) {
        return NS_ERR_ARG;
    }
    port->now_ms += dt_ms;
    return NS_OK;
}

ns_err_t ns_host_tick(ns_host_port_t *port, ns_node_t *node, const ns_pose_t *pose,
                      const ns_beam_t *beams, size_t n_beams)
{
    ns_err_t err;
    if (port == NULL) {
        return NS_ERR_ARG;
    }
    err = ns_node_tick(node, port->now_ms, pose, beams, n_beams, port->tx, sizeof port->tx,
                       &port->tx_len);
    if (err == NS_OK && port->send != NULL) {
        port->send(port->user, port->tx, port->tx_len);
    }
    return err;
}

ns_err_t ns_host_receive(ns_host_port_t *port, ns_node_t *node, const uint8_t *buf, size_t len)
{
    if (port == NULL) {
        return NS_ERR_ARG;
    }
    return ns_node_on_packet(node, buf, len, port->now_ms);
}

/*
 * The example application of the netsim ESP-IDF port: it owns app_main, describes the robot
 * (16 IR beams evenly spaced, 30 cm range, the default EKF and controller) and hands the port
 * its two hooks. This board has no drivers: read_sensors reports a robot standing still that
 * sees nothing (every beam at full range, no hit) and drive only logs the command now and
 * then. A robot's application replaces exactly these two functions with its IR array,
 * odometry and gyro reads (bias-corrected: the start-up calibration is the application's) and
 * its motor driver.
 */
#include <stdint.h>

#include "esp_err.h"
#include "esp_log.h"

#include "ns_port_esp.h"

#define APP_BEAMS 16
#define APP_RANGE_CM 30

static const char *TAG = "robot";

/* 2*pi*k/16 rad in Q16.16 centiradians (k = 0 .. 15), as the simulator's beam layout. */
static const int32_t k_beam_crad_q[APP_BEAMS] = {
    0,        2573593,  5147185,  7720778,  10294371, 12867964, 15441556, 18015149,
    20588742, 23162334, 25735927, 28309520, 30883112, 33456705, 36030298, 38603891};

/* ESP-IDF's startup task calls it; no IDF header declares it. */
void app_main(void);

static ns_port_esp_config_t s_app;

static esp_err_t read_sensors(void *user, uint32_t now_ms, ns_port_sensors_t *out)
{
    int k;
    (void)user;
    (void)now_ms;
    out->d_left_q = 0;
    out->d_right_q = 0;
    out->dtheta_crad_q = 0;
    for (k = 0; k < APP_BEAMS; k++) {
        out->ranges_cm_q[k] = APP_RANGE_CM * 65536;
        out->ranges_mm[k] = APP_RANGE_CM * 10;
        out->ranges_m[k] = (ns_tfc_real_t)(APP_RANGE_CM * 65536 / 100); /* Q16.16 m */
        out->hits[k] = 0;
    }
    return ESP_OK;
}

static void drive(void *user, ns_tfc_real_t v_m_s, ns_tfc_real_t omega_rad_s)
{
    static uint32_t calls;
    (void)user;
    if (calls++ % 100u == 0u) { /* every 5 s */
        /* The command is Q16.16 (decision 0890). */
        ESP_LOGI(TAG, "command v %d mm/s, omega %d mrad/s", (int)((int64_t)v_m_s * 1000 / 65536),
                 (int)((int64_t)omega_rad_s * 1000 / 65536));
    }
}

void app_main(void)
{
    int k;
    s_app.read_sensors = read_sensors;
    s_app.drive = drive;
    s_app.user = NULL;
    s_app.robot.n_beams = APP_BEAMS;
    for (k = 0; k < APP_BEAMS; k++) {
        s_app.robot.ekf_angles_crad_q[k] = k_beam_crad_q[k];
        s_app.robot.sense_angles_crad_q[k] = k_beam_crad_q[k];
        /* Q16.16 centiradians to Q16.16 radians, rounded to nearest. */
        s_app.robot.tfc_angles_rad[k] = (ns_tfc_real_t)((k_beam_crad_q[k] + 50) / 100);
    }
    s_app.robot.max_range_mm = APP_RANGE_CM * 10;
    s_app.robot.envelope_cm = 5;
    s_app.robot.calibration_ticks = 20; /* 1 s holding still, as the simulator's robots */
    s_app.robot.nbr_max_age_ms = 2000;
    /* EkfConfig(max_range_cm=30) and TfcConfig(), the simulator's defaults. */
    if (ns_ekf_config_default(&s_app.ekf, APP_RANGE_CM * 65536) != NS_OK ||
        ns_tfc_config_default(&s_app.tfc) != NS_OK) {
        ESP_LOGE(TAG, "filter or controller defaults refused");
        return;
    }
    /* Start at the map's centre (2 m, 2 m) facing east, with the simulator's variances. */
    s_app.x_q = 200 * 65536;
    s_app.y_q = 200 * 65536;
    s_app.th_q = 0;
    s_app.var_xy_q = 65536;
    s_app.var_th_q = 65536;
    s_app.auth = NULL; /* plain frames; a keyed swarm points this at its ns_auth_config_t */
    ESP_ERROR_CHECK(ns_port_esp_start(&s_app));
}

# ESP-IDF component manifest of the netsim firmware core (ESP32-S3 target, ESP-NOW radio).
version: "0.1.0"
description: "netsim robot firmware: ATOP mapping, PDE packing, SCC merge, BA-EKF and TFC in one 20 Hz tick over ESP-NOW (C99, no malloc); the application owns app_main (port/esp_idf/example)"
url: "https://example.invalid/netsim"
targets:
  - esp32s3
dependencies:
  idf: ">=5.0"

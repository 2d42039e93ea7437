# ESP-IDF component manifest of the netsim firmware core (ESP32-S3 target, ESP-NOW radio).
version: "0.1.0"
description: "netsim protocol node: ATOP mapping, PDE packing, SCC merge over ESP-NOW (C99, no malloc)"
url: "https://example.invalid/netsim"
targets:
  - esp32s3
dependencies:
  idf: ">=5.0"

idf_component_register(SRCS "app_main.c" PRIV_REQUIRES firmware)

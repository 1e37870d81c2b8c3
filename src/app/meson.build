# src/app: the app's helpers (headless replay runner, kiosk config file) beside src/app.c.
mt_app_sources += files('replay.c', 'kiosk_config.c')

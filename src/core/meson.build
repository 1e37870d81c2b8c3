mt_sources += files('error.c', 'json.c', 'log.c')

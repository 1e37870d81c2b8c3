mt_sources += files('atomic_file.c', 'error.c', 'json.c', 'log.c', 'sort.c', 'parse.c', 'input_file.c')

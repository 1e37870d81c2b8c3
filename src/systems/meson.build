# src/systems: per-frame systems gluing the modules to the world.
mt_app_sources += files('parts.c', 'scene.c')

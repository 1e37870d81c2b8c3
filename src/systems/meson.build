# src/systems: per-frame systems gluing the modules to the world.
mt_app_sources += files('deform.c', 'parts.c', 'scene.c', 'touch.c')

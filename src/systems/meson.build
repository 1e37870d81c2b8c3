# src/systems: per-frame systems gluing the modules to the world.
mt_app_sources += files('deform.c', 'parts.c', 'record.c', 'scene.c', 'touch.c', 'ui.c', 'kiosk.c')
# The GLFW mouse backend needs GLFW, so it lives with the app library.
mt_app_sources += files('../input/glfw_mouse.c')

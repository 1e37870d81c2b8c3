# src/systems: the per-frame systems gluing the modules to the world (their own library, mt_systems).
# world.c and parts.c register no system: helpers every system may call (tests/test_systems.c).
mt_systems_sources += files(
  'world.c', 'parts.c', 'job_results.c', 'deform.c', 'deform_prebind.c', 'deform_interim.c', 'touch.c', 'controls.c', 'overlay.c', 'kiosk.c',
  'record.c', 'record_input.c', 'record_store.c', 'record_files.c', 'record_timeline.c', 'scene.c')
# The GLFW mouse backend needs GLFW, so it lives with the app library.
mt_app_sources += files('../input/glfw_mouse.c')

# src/input: the touch event stream and its sources (replay scripts, libinput; the GLFW mouse is in src/systems).
mt_sources += files('replay.c', 'gesture.c', 'arcball.c', 'event_queue.c')

# The libinput touch backend (udev seat or one device path). Its own library,
# because it alone links libinput and libudev; without them it builds as stubs
# that return MT_ERR_UNSUPPORTED, and the app keeps the mouse. It uses
# core/error and core/log: link it together with mt_dep.
libinput_dep = dependency('libinput', required : false)
libudev_dep = dependency('libudev', required : false)
mt_have_libinput = libinput_dep.found() and libudev_dep.found()
if not mt_have_libinput
  message('libinput/libudev not found: touch input (libinput backend) is built as stubs; ' +
    'install libinput-dev and libudev-dev for touch screens')
endif
mt_libinput_args = mt_have_libinput ? ['-DMT_HAVE_LIBINPUT=1'] : []
mt_libinput_ext_deps = mt_have_libinput ? [libinput_dep, libudev_dep] : []
# The library is compiled against the headers only; the app links the real
# libraries through mt_libinput_dep. tests/test_libinput.c links through
# mt_libinput_test_dep, without them: a libinput call missing from
# mt_libinput_wraps is a link error there, never a call into the real library.
mt_libinput_headers = []
foreach dep : mt_libinput_ext_deps
  mt_libinput_headers += dep.partial_dependency(compile_args : true, includes : true)
endforeach
mt_libinput_lib = static_library('mt_libinput', 'libinput_touch.c',
  include_directories : inc,
  c_args : mt_libinput_args,
  dependencies : [m_dep] + mt_libinput_headers)
mt_libinput_dep = declare_dependency(link_with : mt_libinput_lib, include_directories : inc,
  dependencies : [m_dep] + mt_libinput_ext_deps)
mt_libinput_test_dep = declare_dependency(link_with : mt_libinput_lib, include_directories : inc,
  dependencies : [m_dep] + mt_libinput_headers)
# Every libinput/udev/libc function the backend calls, so that
# tests/test_libinput.c can replace them all at link time (-Wl,--wrap=...).
# Keep in step with libinput_touch.c (the test does not link libinput, so a
# missing entry fails its link).
mt_libinput_wraps = ['udev_new', 'udev_unref',
  'libinput_udev_create_context', 'libinput_udev_assign_seat',
  'libinput_path_create_context', 'libinput_path_add_device', 'libinput_unref',
  'libinput_log_set_handler', 'libinput_log_set_priority', 'libinput_get_fd',
  'libinput_dispatch', 'libinput_get_event', 'libinput_event_destroy',
  'libinput_event_get_type', 'libinput_event_get_device', 'libinput_event_get_touch_event',
  'libinput_event_touch_get_seat_slot', 'libinput_event_touch_get_time_usec',
  'libinput_event_touch_get_x_transformed', 'libinput_event_touch_get_y_transformed',
  'libinput_device_get_name', 'libinput_device_get_sysname', 'libinput_device_has_capability',
  'libinput_device_config_calibration_has_matrix', 'libinput_device_config_calibration_set_matrix',
  'libinput_config_status_to_str', 'open', 'open64']

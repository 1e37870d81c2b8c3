# src/input: the touch event stream and its sources (replay scripts; libinput and GLFW later).
mt_sources += files('replay.c', 'gesture.c', 'arcball.c')

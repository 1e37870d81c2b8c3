/* GLFW mouse backend: one finger from the left button, a second simulated finger with Ctrl (DESIGN §5). */
#ifndef MT_INPUT_GLFW_MOUSE_H
#define MT_INPUT_GLFW_MOUSE_H

#include "input/events.h"

#include <stdbool.h>
#include <stdint.h>

/* Where the backend delivers its events (the app's touch queue). */
typedef void (*glfw_mouse_sink_fn)(void *user, const input_event_t *ev);

/* GLFW 3.3 has no touch API: the mouse is finger 0 (left button held), and
 * while Ctrl is held a left click places finger 1 instead, which stays down
 * where it was put until Ctrl is released — so two-finger work (two handles)
 * is possible without a touch screen. Positions are normalised to [0,1]² of
 * the window from the top-left. Installs GLFW callbacks on `window`
 * (a GLFWwindow*); main thread only, like GLFW. */
typedef struct glfw_mouse {
    void *window;
    glfw_mouse_sink_fn sink;
    void *user;
    bool finger_down[2];
    double x, y; /* last cursor position, normalised */
} glfw_mouse_t;

void glfw_mouse_attach(glfw_mouse_t *m, void *window, glfw_mouse_sink_fn sink, void *user);
/* Call from the window's key callback (GLFW allows one): lifts the simulated
 * second finger when Ctrl is released. */
void glfw_mouse_key(glfw_mouse_t *m);

#endif

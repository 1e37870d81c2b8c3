/* GLFW mouse backend: translates mouse buttons and motion into the touch event stream. */
#include "input/glfw_mouse.h"

#include "core/clock.h"

#ifdef MT_HAVE_GLFW
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

/* GLFW keeps one user pointer per window, which the app owns; the backend
 * serves the one window of the process through this instead. */
static glfw_mouse_t *g_mouse;

static void emit(glfw_mouse_t *m, input_event_type_t type, uint32_t slot)
{
    input_event_t ev = {.type = type, .slot = slot, .x = (float)m->x, .y = (float)m->y, .time = mt_now()};
    m->sink(m->user, &ev);
}

static void on_button(GLFWwindow *w, int button, int action, int mods)
{
    glfw_mouse_t *m = g_mouse;
    if (!m || button != GLFW_MOUSE_BUTTON_LEFT)
        return;
    uint32_t slot = (mods & GLFW_MOD_CONTROL) || m->finger_down[1] ? 1 : 0;
    if (action == GLFW_PRESS && !m->finger_down[slot]) {
        m->finger_down[slot] = true;
        emit(m, INPUT_DOWN, slot);
    } else if (action == GLFW_RELEASE && slot == 0 && m->finger_down[0]) {
        m->finger_down[0] = false;
        emit(m, INPUT_UP, 0);
    } else if (action == GLFW_RELEASE && slot == 1 && !(mods & GLFW_MOD_CONTROL) && m->finger_down[0]) {
        m->finger_down[0] = false;
        emit(m, INPUT_UP, 0);
    }
    emit(m, INPUT_FRAME, slot);
}

static void on_cursor(GLFWwindow *w, double x, double y)
{
    glfw_mouse_t *m = g_mouse;
    int ww = 1, wh = 1;
    glfwGetWindowSize(w, &ww, &wh);
    if (!m || ww <= 0 || wh <= 0)
        return;
    m->x = x / ww;
    m->y = y / wh;
    /* Finger 1 stays where it was placed; the cursor moves finger 0, or
     * finger 1 while it is the only one down. */
    if (m->finger_down[0])
        emit(m, INPUT_MOTION, 0);
    else if (m->finger_down[1] && glfwGetMouseButton(w, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS)
        emit(m, INPUT_MOTION, 1);
    else
        return;
    emit(m, INPUT_FRAME, 0);
}

static void on_key_mod(glfw_mouse_t *m, GLFWwindow *w)
{
    /* Ctrl released: the simulated second finger lifts. */
    if (m->finger_down[1] && glfwGetKey(w, GLFW_KEY_LEFT_CONTROL) != GLFW_PRESS &&
        glfwGetKey(w, GLFW_KEY_RIGHT_CONTROL) != GLFW_PRESS) {
        m->finger_down[1] = false;
        emit(m, INPUT_UP, 1);
        emit(m, INPUT_FRAME, 1);
    }
}

void glfw_mouse_attach(glfw_mouse_t *m, void *window, glfw_mouse_sink_fn sink, void *user)
{
    *m = (glfw_mouse_t){.window = window, .sink = sink, .user = user};
    g_mouse = m;
    glfwSetMouseButtonCallback(window, on_button);
    glfwSetCursorPosCallback(window, on_cursor);
}

void glfw_mouse_key(glfw_mouse_t *m)
{
    if (m && m->window)
        on_key_mod(m, m->window);
}
#else
void glfw_mouse_attach(glfw_mouse_t *m, void *window, glfw_mouse_sink_fn sink, void *user)
{
    (void)window;
    *m = (glfw_mouse_t){.sink = sink, .user = user};
}

void glfw_mouse_key(glfw_mouse_t *m) { (void)m; }
#endif

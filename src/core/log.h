/* Logging to stderr as "level component: message", one line each, journal-friendly. */
#ifndef MT_CORE_LOG_H
#define MT_CORE_LOG_H

typedef enum mt_log_level {
    MT_LOG_ERROR = 0,
    MT_LOG_WARN = 1,
    MT_LOG_INFO = 2,
    MT_LOG_DEBUG = 3,
} mt_log_level_t;

/* Messages above this level are dropped. Default: MT_LOG_WARN, or the value of
 * MORPHTABLE_LOG (error|warn|info|debug) read on first use. Thread-safe. */
void mt_log_set_level(mt_log_level_t level);
mt_log_level_t mt_log_get_level(void);

/* Writes "<level> <component>: <message>\n" to stderr in one write so lines
 * from several threads never interleave. Thread-safe. */
void mt_log(mt_log_level_t level, const char *component, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

#define MT_ERROR(comp, ...) mt_log(MT_LOG_ERROR, comp, __VA_ARGS__)
#define MT_WARN(comp, ...) mt_log(MT_LOG_WARN, comp, __VA_ARGS__)
#define MT_INFO(comp, ...) mt_log(MT_LOG_INFO, comp, __VA_ARGS__)
#define MT_DEBUG(comp, ...) mt_log(MT_LOG_DEBUG, comp, __VA_ARGS__)

#endif

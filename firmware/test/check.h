/* A minimal test harness: CHECK counts, reports the failed condition and carries on. */
#ifndef SOLARTRACK_TEST_CHECK_H
#define SOLARTRACK_TEST_CHECK_H

#include <stdio.h>
#include <string.h>

static int g_checks;
static int g_failures;
static int g_cases;
static const char *g_case = "";

#define CHECK(cond, ...)                                                                   \
    do {                                                                                   \
        g_checks++;                                                                        \
        if (!(cond)) {                                                                     \
            g_failures++;                                                                  \
            fprintf(stderr, "%s:%d: [%s] failed: %s: ", __FILE__, __LINE__, g_case, #cond); \
            fprintf(stderr, __VA_ARGS__);                                                  \
            fputc('\n', stderr);                                                           \
        }                                                                                  \
    } while (0)

static inline void begin_case(const char *name)
{
    g_case = name;
    g_cases++;
}

static inline int finish(const char *suite)
{
    printf("%s: %d cases, %d checks, %d failures\n", suite, g_cases, g_checks, g_failures);
    return g_failures == 0 ? 0 : 1;
}

static inline int bytes_equal(const unsigned char *a, size_t na, const unsigned char *b, size_t nb)
{
    return na == nb && (na == 0u || memcmp(a, b, na) == 0);
}

static inline void print_hex(const char *label, const unsigned char *p, size_t n)
{
    fprintf(stderr, "  %s (%zu):", label, n);
    for (size_t i = 0; i < n; i++) {
        fprintf(stderr, "%02x", p[i]);
    }
    fputc('\n', stderr);
}

#endif /* SOLARTRACK_TEST_CHECK_H */

/*
 * Fuzz test of the receiver (protocol.c) and of the application's receive path (app.c),
 * built with -fsanitize=address,undefined -fno-sanitize-recover=all: any out-of-bounds
 * access or undefined behaviour aborts.
 *
 * A seeded PRNG builds a stream of pieces: valid frames of every type (and of unknown types,
 * other versions, wrong lengths) for every direction, random garbage, truncated frames,
 * frames with flipped bits, splices of two frames, runs of non-zero bytes around the 65-byte
 * limit, zero runs. The stream goes to the decoder one byte at a time; independently, the
 * test splits it at the zeros and classifies each segment with its own reference code (its
 * own COBS decoder, a bitwise CRC, its own type table). Every delimiter must give the same
 * outcome in both: accepted, or dropped with the same reason. Every accepted frame must carry
 * a CRC that the test recomputes bit by bit, a type of the direction's table and the type's
 * body length.
 *
 *   test_fuzz [--seed N] [--bytes N] [--seconds S]
 */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "app.h"
#include "check.h"
#include "protocol.h"

/* ---- PRNG: splitmix64 ---- */
static uint64_t g_rng;

static uint64_t rnd(void)
{
    uint64_t z = (g_rng += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static uint32_t below(uint32_t n)
{
    return (uint32_t)(rnd() % n);
}

/* ---- The reference: written apart from protocol.c, deliberately simple ---- */

static uint16_t ref_crc(const uint8_t *data, size_t len)
{
    uint16_t crc = 0xFFFF;
    for (size_t i = 0; i < len; i++) {
        crc = (uint16_t)(crc ^ (uint16_t)(data[i] << 8));
        for (int b = 0; b < 8; b++) {
            if (crc & 0x8000u) {
                crc = (uint16_t)((crc << 1) ^ 0x1021u);
            } else {
                crc = (uint16_t)(crc << 1);
            }
        }
    }
    return crc;
}

/* COBS decode of a zero-free segment: returns the length, or -1 if a code overruns. */
static int ref_cobs(const uint8_t *seg, size_t n, uint8_t *out, size_t cap)
{
    size_t pos = 0;
    size_t w = 0;
    while (pos < n) {
        size_t code = seg[pos];
        if (code == 0 || pos + code > n) {
            return -1;
        }
        for (size_t k = 1; k < code; k++) {
            if (w >= cap) {
                return -1;
            }
            out[w++] = seg[pos + k];
        }
        pos += code;
        if (code < 0xFF && pos < n) {
            if (w >= cap) {
                return -1;
            }
            out[w++] = 0;
        }
    }
    return (int)w;
}

static int ref_body_len(enum proto_direction dir, uint8_t type)
{
    /* {type, body length, accepted by board, by simulated board, by host} */
    static const int table[][5] = {
        {0x01, 28, 0, 0, 1}, {0x02, 5, 1, 1, 0}, {0x03, 8, 1, 1, 0},  {0x04, 10, 0, 0, 1},
        {0x05, 13, 0, 0, 1}, {0x06, 0, 1, 1, 0}, {0x10, 28, 0, 0, 1}, {0x11, 8, 0, 1, 0},
    };
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++) {
        if (table[i][0] == type) {
            return table[i][2 + dir] ? table[i][1] : -1;
        }
    }
    return -1;
}

#define REF_EMPTY (-1)
#define REF_ACCEPT 100

static int ref_classify(enum proto_direction dir, const uint8_t *seg, size_t n, uint8_t *payload,
                        int *plen)
{
    if (n == 0) {
        return REF_EMPTY;
    }
    if (n > 65) {
        return PROTO_DROP_OVERRUN;
    }
    *plen = ref_cobs(seg, n, payload, 64);
    if (*plen < 0) {
        return PROTO_DROP_COBS;
    }
    if (*plen < 6) {
        return PROTO_DROP_SHORT;
    }
    size_t m = (size_t)*plen;
    uint16_t wire_crc = (uint16_t)(payload[m - 2] | (payload[m - 1] << 8));
    if (ref_crc(payload, m - 2) != wire_crc) {
        return PROTO_DROP_CRC;
    }
    if (payload[0] != 1) {
        return PROTO_DROP_VERSION;
    }
    int expected = ref_body_len(dir, payload[1]);
    if (expected < 0) {
        return PROTO_DROP_TYPE;
    }
    if ((int)m - 6 != expected) {
        return PROTO_DROP_LENGTH;
    }
    return REF_ACCEPT;
}

/* ---- Stream pieces ---- */

typedef struct {
    uint8_t *data;
    size_t n;
    size_t cap;
} buf_t;

static void put(buf_t *b, uint8_t byte)
{
    if (b->n == b->cap) {
        b->cap = b->cap ? 2 * b->cap : 4096;
        b->data = realloc(b->data, b->cap);
        if (b->data == NULL) {
            fprintf(stderr, "out of memory\n");
            exit(2);
        }
    }
    b->data[b->n++] = byte;
}

static void put_all(buf_t *b, const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        put(b, p[i]);
    }
}

/* A frame built here (not by protocol.c's encoder): payload, bitwise CRC, COBS by hand. */
static size_t make_frame(uint8_t *wire, size_t cap)
{
    static const uint8_t types[] = {0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x10, 0x11};
    static const int lens[] = {28, 5, 8, 10, 13, 0, 28, 8};
    uint8_t payload[80];
    size_t k = below(8);
    uint8_t type = types[k];
    int body = lens[k];
    uint32_t r = below(100);
    if (r < 8) {
        type = (uint8_t)below(256); /* any type */
    }
    if (r >= 8 && r < 16) {
        body = (int)below(66); /* any length, up to past the limit */
    }
    payload[0] = r >= 16 && r < 20 ? (uint8_t)below(256) : 1u;
    payload[1] = type;
    payload[2] = (uint8_t)below(256);
    payload[3] = (uint8_t)below(256);
    bool sparse = below(4) == 0; /* many zeros in the body */
    for (int i = 0; i < body; i++) {
        payload[4 + i] = sparse && below(2) ? 0u : (uint8_t)below(256);
    }
    size_t m = 4u + (size_t)body;
    uint16_t crc = ref_crc(payload, m);
    payload[m] = (uint8_t)(crc & 0xFF);
    payload[m + 1] = (uint8_t)(crc >> 8);
    m += 2;
    /* COBS: each block is the bytes up to the next zero, at most 254. */
    size_t w = 0;
    size_t i = 0;
    for (;;) {
        size_t start = i;
        while (i < m && payload[i] != 0 && i - start < 254) {
            i++;
        }
        size_t run = i - start;
        if (w + 1 + run > cap) {
            return 0;
        }
        wire[w++] = (uint8_t)(run + 1);
        memcpy(&wire[w], &payload[start], run);
        w += run;
        if (i < m && payload[i] == 0) {
            i++;
            if (i == m) {
                if (w >= cap) {
                    return 0;
                }
                wire[w++] = 1; /* a zero at the very end */
                break;
            }
            continue;
        }
        if (i >= m) {
            break;
        }
    }
    if (w >= cap) {
        return 0;
    }
    wire[w++] = 0;
    return w;
}

static void add_piece(buf_t *s)
{
    uint8_t a[200];
    uint8_t b[200];
    size_t na, nb;
    switch (below(10)) {
    case 0: /* garbage, a few zeros in it */
        for (uint32_t i = 0, n = 1 + below(100); i < n; i++) {
            put(s, below(20) == 0 ? 0u : (uint8_t)below(256));
        }
        break;
    case 1: /* a truncated frame: runs into the next piece */
        na = make_frame(a, sizeof a);
        if (na > 1) {
            put_all(s, a, below((uint32_t)na - 1));
        }
        break;
    case 2: /* bit flips */
        na = make_frame(a, sizeof a);
        for (uint32_t f = 0, n = 1 + below(3); f < n && na > 0; f++) {
            a[below((uint32_t)na)] ^= (uint8_t)(1u << below(8));
        }
        put_all(s, a, na);
        break;
    case 3: /* a splice: the head of one frame, the tail of another */
        na = make_frame(a, sizeof a);
        nb = make_frame(b, sizeof b);
        if (na > 1 && nb > 1) {
            put_all(s, a, below((uint32_t)na));
            size_t from = below((uint32_t)nb);
            put_all(s, &b[from], nb - from);
        }
        break;
    case 4: /* non-zero runs around the 65-byte limit */
        for (uint32_t i = 0, n = 60 + below(12); i < n; i++) {
            put(s, (uint8_t)(1 + below(255)));
        }
        put(s, 0);
        break;
    case 5: /* zero runs (empty frames) */
        for (uint32_t i = 0, n = 1 + below(4); i < n; i++) {
            put(s, 0);
        }
        break;
    case 6: /* a byte dropped or duplicated */
        na = make_frame(a, sizeof a);
        if (na > 2) {
            size_t at = below((uint32_t)na - 1);
            bool dup = below(2);
            for (size_t i = 0; i < na; i++) {
                if (i == at && !dup) {
                    continue;
                }
                put(s, a[i]);
                if (i == at && dup) {
                    put(s, a[i]);
                }
            }
        }
        break;
    default: /* valid frames, sometimes after a flush zero */
        if (below(4) == 0) {
            put(s, 0);
        }
        na = make_frame(a, sizeof a);
        put_all(s, a, na);
        break;
    }
}

/* ---- The checks ---- */

typedef struct {
    uint64_t bytes;
    uint64_t segments;
    uint64_t accepted;
    uint64_t drops[PROTO_DROP_COUNT];
    uint64_t mismatches;
} stats_t;

static void check_stream(enum proto_direction dir, const buf_t *s, stats_t *st)
{
    proto_decoder_t d;
    proto_decoder_init(&d, dir);
    size_t seg_start = 0;
    for (size_t i = 0; i < s->n; i++) {
        proto_frame_t f;
        memset(&f, 0xA5, sizeof f);
        enum proto_rx_result r = proto_decoder_feed(&d, s->data[i], &f);
        if (s->data[i] != 0) {
            CHECK(r == PROTO_RX_NONE, "byte %zu: a result before a zero", i);
            continue;
        }
        uint8_t payload[64];
        int plen = 0;
        int ref = ref_classify(dir, &s->data[seg_start], i - seg_start, payload, &plen);
        seg_start = i + 1;
        st->segments += ref != REF_EMPTY;
        if (ref == REF_EMPTY) {
            CHECK(r == PROTO_RX_NONE, "byte %zu: an empty frame gave %d", i, (int)r);
        } else if (ref == REF_ACCEPT) {
            st->accepted++;
            bool ok = r == PROTO_RX_FRAME;
            CHECK(ok, "byte %zu: the reference accepts, the decoder dropped (%s)", i,
                  proto_drop_name((enum proto_drop)d.last_drop));
            if (ok) {
                /* The accepted frame: legal type and length, and a CRC recomputed here. */
                int expected = ref_body_len(dir, f.type);
                CHECK(expected >= 0 && f.body_len == expected, "type 0x%02x, %u bytes", f.type,
                      f.body_len);
                uint8_t rebuilt[64];
                rebuilt[0] = f.version;
                rebuilt[1] = f.type;
                rebuilt[2] = (uint8_t)(f.seq & 0xFF);
                rebuilt[3] = (uint8_t)(f.seq >> 8);
                memcpy(&rebuilt[4], f.body, f.body_len);
                size_t m = 4u + f.body_len;
                uint16_t crc = ref_crc(rebuilt, m);
                CHECK((size_t)plen == m + 2 && payload[m] == (crc & 0xFF) &&
                          payload[m + 1] == (crc >> 8) && memcmp(rebuilt, payload, m) == 0,
                      "byte %zu: frame differs from the payload or its CRC", i);
            } else {
                st->mismatches++;
            }
        } else {
            st->drops[ref]++;
            bool ok = r == PROTO_RX_DROPPED && d.last_drop == (uint8_t)ref;
            CHECK(ok, "byte %zu: reference %s, decoder %s (%d)", i,
                  proto_drop_name((enum proto_drop)ref),
                  r == PROTO_RX_DROPPED ? proto_drop_name((enum proto_drop)d.last_drop) : "-",
                  (int)r);
            st->mismatches += !ok;
        }
        if (g_failures > 20) {
            fprintf(stderr, "too many failures, stopping\n");
            exit(1);
        }
    }
    uint64_t sum = 0;
    for (int k = 0; k < PROTO_DROP_COUNT; k++) {
        sum += d.drops[k];
    }
    CHECK(sum == d.dropped, "per-reason counters");
    st->bytes += s->n;
}

/* The other entry points with random lengths and capacities (sanitizers watch the edges). */
static void fuzz_functions(uint32_t rounds)
{
    for (uint32_t r = 0; r < rounds; r++) {
        size_t n = below(300);
        uint8_t *in = malloc(n + 1);
        for (size_t i = 0; i < n; i++) {
            in[i] = (uint8_t)below(256);
        }
        size_t cap = below(320);
        uint8_t *out = malloc(cap + 1);
        size_t m = 0;
        if (proto_cobs_decode(in, n, out, cap, &m)) {
            CHECK(m <= cap, "decoded %zu into %zu", m, cap);
            /* A successful decode re-encodes within one byte per 254 plus one. */
            uint8_t *again = malloc(m + m / 254 + 2);
            size_t e = proto_cobs_encode(out, m, again, m + m / 254 + 2);
            CHECK(e > 0, "re-encoding");
            free(again);
        }
        size_t e = proto_cobs_encode(in, n, out, cap);
        CHECK(e <= cap, "encoded %zu into %zu", e, cap);
        uint8_t body[PROTO_MAX_BODY + 8];
        size_t blen = below(PROTO_MAX_BODY + 8);
        memset(body, 0x5A, sizeof body);
        uint8_t wire[PROTO_MAX_FRAME];
        size_t fcap = below(PROTO_MAX_FRAME + 1);
        size_t fn = proto_frame_encode((uint8_t)below(256), (uint16_t)below(65536), body, blen,
                                       wire, fcap);
        CHECK(fn <= fcap && (blen <= PROTO_MAX_BODY || fn == 0), "frame of %zu", blen);
        free(in);
        free(out);
    }
}

static bool tx_sink(void *ctx, const uint8_t *data, size_t len)
{
    size_t *count = ctx;
    (void)data;
    *count += len;
    return true;
}

static void apply_sink(void *ctx, const int16_t duty[2], bool current)
{
    (void)ctx;
    (void)current;
    CHECK(duty[0] >= -10000 && duty[0] <= 10000 && duty[1] >= -10000 && duty[1] <= 10000,
          "duties %d %d", duty[0], duty[1]);
}

static void period_sink(void *ctx, uint16_t period_us)
{
    (void)ctx;
    CHECK(period_us >= 250 && period_us <= 10000, "period %u", period_us);
}

static bool reset_sink(void *ctx, const float q[2])
{
    (void)ctx;
    (void)q;
    return true;
}

/* The whole receive path of a simulated board with valid-looking host frames among noise. */
static void fuzz_app(const buf_t *s)
{
    size_t sent = 0;
    app_t a;
    app_io_t io = {&sent, tx_sink, apply_sink, period_sink, reset_sink};
    app_init(&a, PROTO_VARIANT_QEMU, &io);
    app_boot(&a);
    uint32_t t = 0;
    app_sample_t sample;
    memset(&sample, 0, sizeof sample);
    for (size_t i = 0; i < s->n; i++) {
        app_rx_byte(&a, s->data[i], t);
        if ((i & 63u) == 63u) {
            t += 1000u;
            sample.current_ma[0] = (int16_t)below(65536);
            sample.supply_mv = (uint16_t)below(65536);
            sample.supply_measured = below(2);
            sample.driver_fault = below(64) == 0;
            app_period(&a, t, &sample, NULL);
        }
    }
    CHECK(a.dec.accepted + a.dec.dropped > 0u, "frames ended");
}

int main(int argc, char **argv)
{
    uint64_t seed = 20261217u;
    uint64_t target = 4000000u;
    double seconds = 6.0;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (strcmp(argv[i], "--seed") == 0) {
            seed = strtoull(argv[i + 1], NULL, 10);
        } else if (strcmp(argv[i], "--bytes") == 0) {
            target = strtoull(argv[i + 1], NULL, 10);
        } else if (strcmp(argv[i], "--seconds") == 0) {
            seconds = strtod(argv[i + 1], NULL);
        }
    }
    g_rng = seed;
    begin_case("fuzz");
    clock_t start = clock();
    stats_t st;
    memset(&st, 0, sizeof st);
    static const enum proto_direction dirs[] = {PROTO_RX_BOARD, PROTO_RX_SIM_BOARD,
                                                PROTO_RX_HOST};
    uint64_t chunk = 0;
    bool timed_out = false;
    while (st.bytes < target) {
        buf_t s = {NULL, 0, 0};
        while (s.n < 16384) {
            add_piece(&s);
        }
        enum proto_direction dir = dirs[chunk % 3];
        check_stream(dir, &s, &st);
        if (chunk % 8 == 0) {
            fuzz_app(&s);
        }
        free(s.data);
        chunk++;
        if ((double)(clock() - start) / CLOCKS_PER_SEC > seconds) {
            timed_out = true;
            break;
        }
    }
    fuzz_functions(20000);
    double elapsed = (double)(clock() - start) / CLOCKS_PER_SEC;
    printf("fuzz: seed %llu, %llu bytes, %llu frames ended: %llu accepted, dropped: overrun %llu"
           " cobs %llu short %llu crc %llu version %llu type %llu length %llu; %.2f s CPU%s\n",
           (unsigned long long)seed, (unsigned long long)st.bytes,
           (unsigned long long)st.segments, (unsigned long long)st.accepted,
           (unsigned long long)st.drops[0], (unsigned long long)st.drops[1],
           (unsigned long long)st.drops[2], (unsigned long long)st.drops[3],
           (unsigned long long)st.drops[4], (unsigned long long)st.drops[5],
           (unsigned long long)st.drops[6], elapsed, timed_out ? " (time bound reached)" : "");
    /* Every reason and acceptance must have been exercised, else the stream is too tame. */
    CHECK(st.accepted > 1000u, "only %llu frames accepted", (unsigned long long)st.accepted);
    for (int k = 0; k < PROTO_DROP_COUNT; k++) {
        CHECK(st.drops[k] > 100u, "reason %s seen %llu times", proto_drop_name((enum proto_drop)k),
              (unsigned long long)st.drops[k]);
    }
    CHECK(st.bytes >= 1000000u, "at least a million bytes (%llu)", (unsigned long long)st.bytes);
    CHECK(st.mismatches == 0u, "%llu mismatches", (unsigned long long)st.mismatches);
    return finish("test_fuzz");
}

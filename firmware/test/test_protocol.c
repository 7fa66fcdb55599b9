/*
 * protocol.c against docs/protocol_vectors.json: CRC, COBS, every frame both ways, every
 * frame a receiver must drop with exactly its reason, the mixed stream.
 */
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>

#include "check.h"
#include "protocol.h"
#include "vectors.h"

static bool board_bound(uint8_t type)
{
    return type == PROTO_COMMAND || type == PROTO_CONFIG || type == PROTO_INFO_REQUEST ||
           type == PROTO_SIM_RESET;
}

static void test_crc(void)
{
    for (size_t i = 0; i < VEC_COUNT(VEC_CRC); i++) {
        begin_case("crc");
        const vec_crc_t *v = &VEC_CRC[i];
        uint16_t crc = proto_crc16(v->data, v->len);
        CHECK(crc == v->crc, "vector %zu: 0x%04X, expected 0x%04X", i, crc, v->crc);
    }
}

static void test_cobs(void)
{
    for (size_t i = 0; i < VEC_COUNT(VEC_COBS); i++) {
        begin_case("cobs");
        const vec_cobs_t *v = &VEC_COBS[i];
        uint8_t enc[300];
        uint8_t dec[300];
        size_t n = proto_cobs_encode(v->decoded, v->decoded_len, enc, sizeof enc);
        CHECK(bytes_equal(enc, n, v->encoded, v->encoded_len), "vector %zu: encoding", i);
        if (!bytes_equal(enc, n, v->encoded, v->encoded_len)) {
            print_hex("got", enc, n);
            print_hex("expected", v->encoded, v->encoded_len);
        }
        size_t m = 0;
        bool ok = proto_cobs_decode(v->encoded, v->encoded_len, dec, sizeof dec, &m);
        CHECK(ok && bytes_equal(dec, m, v->decoded, v->decoded_len), "vector %zu: decoding", i);
        /* One byte short of room: the encoder and decoder refuse instead of overflowing
         * (the buffers are exactly sized on the heap, so AddressSanitizer would see it). */
        uint8_t *tight = malloc(v->encoded_len);
        CHECK(tight != NULL, "malloc");
        if (tight != NULL) {
            CHECK(proto_cobs_encode(v->decoded, v->decoded_len, tight, v->encoded_len - 1u) ==
                      0u, "vector %zu: encoding into %zu bytes", i, v->encoded_len - 1u);
            free(tight);
        }
        if (v->decoded_len > 0u) {
            uint8_t *small = malloc(v->decoded_len - 1u + 1u);
            CHECK(!proto_cobs_decode(v->encoded, v->encoded_len, small, v->decoded_len - 1u, &m),
                  "vector %zu: decoding into %zu bytes", i, v->decoded_len - 1u);
            free(small);
        }
    }
    /* Invalid encodings (a code byte past the end, a zero inside), each from a heap copy of
     * exactly its size, so that reading one byte too far is an AddressSanitizer error. */
    static const struct {
        const char *bytes;
        size_t len;
    } invalid[] = {
        {"\x05\x11\x22\x33", 4}, {"\x02", 1}, {"\x03\x11\x00", 3}, {"\x00", 1},
        {"\x01\x04\x11\x22", 4}, {"\xff\x01", 2},
    };
    for (size_t i = 0; i < sizeof invalid / sizeof invalid[0]; i++) {
        begin_case("cobs invalid");
        uint8_t *copy = malloc(invalid[i].len);
        uint8_t out[300];
        size_t m;
        memcpy(copy, invalid[i].bytes, invalid[i].len);
        CHECK(!proto_cobs_decode(copy, invalid[i].len, out, sizeof out, &m), "invalid %zu", i);
        free(copy);
    }
    for (size_t i = 0; i < VEC_COUNT(VEC_COBS); i++) {
        begin_case("cobs exact buffers");
        const vec_cobs_t *v = &VEC_COBS[i];
        uint8_t *in = malloc(v->encoded_len);
        uint8_t *out = malloc(v->decoded_len + 1u);
        size_t m = 0;
        memcpy(in, v->encoded, v->encoded_len);
        CHECK(proto_cobs_decode(in, v->encoded_len, out, v->decoded_len, &m) &&
                  bytes_equal(out, m, v->decoded, v->decoded_len),
              "vector %zu", i);
        free(in);
        free(out);
    }
}

static int body_of(const vec_frame_t *v, uint8_t *body)
{
    switch (v->type) {
    case PROTO_TELEMETRY: return (int)proto_pack_telemetry(&v->tm, body);
    case PROTO_COMMAND: return (int)proto_pack_command(&v->cmd, body);
    case PROTO_CONFIG: return (int)proto_pack_config(&v->cfg, body);
    case PROTO_CONFIG_ACK: return (int)proto_pack_config_ack(&v->ack, body);
    case PROTO_INFO: return (int)proto_pack_info(&v->info, body);
    case PROTO_INFO_REQUEST: return 0;
    case PROTO_SIM_TRUTH: return (int)proto_pack_sim_truth(&v->truth, body);
    case PROTO_SIM_RESET: return (int)proto_pack_sim_reset(&v->reset, body);
    default: return -1;
    }
}

static bool config_equal(const proto_config_t *a, const proto_config_t *b)
{
    return a->period_us == b->period_us && a->watchdog_ms == b->watchdog_ms &&
           a->duty_limit == b->duty_limit && a->current_limit_ma == b->current_limit_ma;
}

/* Field by field (no memcmp: structs have padding). */
static bool fields_equal(const vec_frame_t *v, const proto_frame_t *f)
{
    switch (v->type) {
    case PROTO_TELEMETRY: {
        proto_telemetry_t m;
        const proto_telemetry_t *e = &v->tm;
        return proto_unpack_telemetry(f->body, f->body_len, &m) && m.t_us == e->t_us &&
               m.counts[0] == e->counts[0] && m.counts[1] == e->counts[1] &&
               m.current_ma[0] == e->current_ma[0] && m.current_ma[1] == e->current_ma[1] &&
               m.supply_mv == e->supply_mv && m.duty[0] == e->duty[0] &&
               m.duty[1] == e->duty[1] && m.status == e->status &&
               m.last_cmd_seq == e->last_cmd_seq && m.rx_bad == e->rx_bad;
    }
    case PROTO_COMMAND: {
        proto_command_t m;
        return proto_unpack_command(f->body, f->body_len, &m) && m.flags == v->cmd.flags &&
               m.duty[0] == v->cmd.duty[0] && m.duty[1] == v->cmd.duty[1];
    }
    case PROTO_CONFIG: {
        proto_config_t m;
        return proto_unpack_config(f->body, f->body_len, &m) && config_equal(&m, &v->cfg);
    }
    case PROTO_CONFIG_ACK: {
        proto_config_ack_t m;
        return proto_unpack_config_ack(f->body, f->body_len, &m) &&
               m.result == v->ack.result && m.field == v->ack.field &&
               config_equal(&m.config, &v->ack.config);
    }
    case PROTO_INFO: {
        proto_info_t m;
        const proto_info_t *e = &v->info;
        return proto_unpack_info(f->body, f->body_len, &m) && m.protocol == e->protocol &&
               m.fw_major == e->fw_major && m.fw_minor == e->fw_minor &&
               m.fw_patch == e->fw_patch && m.variant == e->variant &&
               config_equal(&m.config, &e->config);
    }
    case PROTO_INFO_REQUEST:
        return f->body_len == 0u;
    case PROTO_SIM_TRUTH: {
        proto_sim_truth_t m;
        const proto_sim_truth_t *e = &v->truth;
        bool same = proto_unpack_sim_truth(f->body, f->body_len, &m) && m.t_us == e->t_us;
        for (int k = 0; k < 2; k++) {
            same = same && m.q[k] == e->q[k] && m.qd[k] == e->qd[k] && m.tau[k] == e->tau[k];
        }
        return same;
    }
    case PROTO_SIM_RESET: {
        proto_sim_reset_t m;
        return proto_unpack_sim_reset(f->body, f->body_len, &m) && m.q[0] == v->reset.q[0] &&
               m.q[1] == v->reset.q[1];
    }
    default:
        return false;
    }
}

/* Feed a whole wire frame; return the number of frames and drops it produced. */
static void feed(proto_decoder_t *d, const uint8_t *wire, size_t n, int *frames, int *drops,
                 proto_frame_t *last)
{
    *frames = 0;
    *drops = 0;
    for (size_t i = 0; i < n; i++) {
        enum proto_rx_result r = proto_decoder_feed(d, wire[i], last);
        *frames += r == PROTO_RX_FRAME;
        *drops += r == PROTO_RX_DROPPED;
    }
}

static void test_frames(void)
{
    for (size_t i = 0; i < VEC_COUNT(VEC_FRAMES); i++) {
        const vec_frame_t *v = &VEC_FRAMES[i];
        begin_case(v->name);
        uint8_t body[PROTO_MAX_BODY];
        int len = body_of(v, body);
        CHECK(len == proto_body_len(v->type), "body length %d", len);

        /* Fields -> exactly the wire bytes. */
        uint8_t wire[PROTO_MAX_FRAME];
        size_t n = proto_frame_encode(v->type, v->seq, body, (size_t)len, wire, sizeof wire);
        CHECK(bytes_equal(wire, n, v->wire, v->wire_len), "encoding");
        if (!bytes_equal(wire, n, v->wire, v->wire_len)) {
            print_hex("got", wire, n);
            print_hex("expected", v->wire, v->wire_len);
        }
        CHECK(proto_frame_encode(v->type, v->seq, body, (size_t)len, wire, v->wire_len - 1u) ==
                  0u, "encoding into one byte less than the frame");
        uint8_t payload[PROTO_MAX_PAYLOAD];
        size_t plen = 0;
        CHECK(proto_cobs_decode(v->wire, v->wire_len - 1u, payload, sizeof payload, &plen) &&
                  bytes_equal(payload, plen, v->payload, v->payload_len),
              "payload");

        /* Wire bytes -> exactly the fields, in the receiver of the frame's direction. */
        proto_decoder_t d;
        proto_decoder_init(&d, board_bound(v->type) ? PROTO_RX_SIM_BOARD : PROTO_RX_HOST);
        proto_frame_t f;
        int frames, drops;
        feed(&d, v->wire, v->wire_len, &frames, &drops, &f);
        CHECK(frames == 1 && drops == 0, "%d frames, %d drops", frames, drops);
        if (frames == 1) {
            CHECK(f.version == PROTO_VERSION && f.type == v->type && f.seq == v->seq,
                  "header %u %u %u", f.version, f.type, f.seq);
            CHECK(fields_equal(v, &f), "fields");
        }
        /* The other direction drops it as an unknown type; a real board drops SIM_RESET. */
        proto_decoder_init(&d, board_bound(v->type) ? PROTO_RX_HOST : PROTO_RX_BOARD);
        feed(&d, v->wire, v->wire_len, &frames, &drops, &f);
        CHECK(frames == 0 && drops == 1 && d.drops[PROTO_DROP_TYPE] == 1u,
              "other direction: %d frames, %d drops", frames, drops);
        proto_decoder_init(&d, PROTO_RX_BOARD);
        feed(&d, v->wire, v->wire_len, &frames, &drops, &f);
        bool real_board_takes = v->type == PROTO_COMMAND || v->type == PROTO_CONFIG ||
                                v->type == PROTO_INFO_REQUEST;
        CHECK(frames == (real_board_takes ? 1 : 0), "real board: %d frames", frames);
    }
}

static void test_bad_frames(void)
{
    static const enum proto_direction dirs[] = {PROTO_RX_BOARD, PROTO_RX_SIM_BOARD,
                                                PROTO_RX_HOST};
    for (size_t i = 0; i < VEC_COUNT(VEC_BAD); i++) {
        const vec_bad_t *v = &VEC_BAD[i];
        begin_case(v->name);
        for (size_t k = 0; k < sizeof dirs / sizeof dirs[0]; k++) {
            /* The host does not take COMMAND at all: its "length" frame is a "type" one. */
            enum proto_drop expected = v->reason;
            if (dirs[k] == PROTO_RX_HOST && expected == PROTO_DROP_LENGTH) {
                expected = PROTO_DROP_TYPE;
            }
            proto_decoder_t d;
            proto_decoder_init(&d, dirs[k]);
            proto_frame_t f;
            int frames, drops;
            feed(&d, v->wire, v->wire_len, &frames, &drops, &f);
            CHECK(frames == 0 && drops == 1, "direction %zu: %d frames, %d drops", k, frames,
                  drops);
            CHECK(d.last_drop == (uint8_t)expected && d.drops[expected] == 1u && d.dropped == 1u,
                  "direction %zu: reason %s, expected %s", k,
                  proto_drop_name((enum proto_drop)d.last_drop), proto_drop_name(expected));
            /* The receiver has resynchronised: a good frame right after is taken. */
            uint8_t body[PROTO_COMMAND_LEN] = {1, 0, 0, 0, 0};
            uint8_t wire[PROTO_MAX_FRAME];
            uint8_t type = dirs[k] == PROTO_RX_HOST ? PROTO_INFO : PROTO_COMMAND;
            uint8_t info_body[PROTO_INFO_LEN] = {1, 0, 1, 0, 1, 0xE8, 3, 5, 0, 0x10, 0x27, 0, 0};
            size_t n = type == PROTO_INFO
                           ? proto_frame_encode(type, 77, info_body, sizeof info_body, wire,
                                                sizeof wire)
                           : proto_frame_encode(type, 77, body, sizeof body, wire, sizeof wire);
            feed(&d, wire, n, &frames, &drops, &f);
            CHECK(frames == 1 && drops == 0 && f.seq == 77, "direction %zu: resync", k);
        }
    }
}

static void test_stream(void)
{
    begin_case("stream");
    proto_decoder_t d;
    proto_decoder_init(&d, PROTO_RX_BOARD);
    size_t got = 0;
    bool order_ok = true;
    for (size_t i = 0; i < VEC_STREAM_LEN; i++) {
        proto_frame_t f;
        if (proto_decoder_feed(&d, VEC_STREAM[i], &f) == PROTO_RX_FRAME) {
            if (got < VEC_COUNT(VEC_STREAM_FRAMES)) {
                order_ok = order_ok && f.type == VEC_STREAM_FRAMES[got].type &&
                           f.seq == VEC_STREAM_FRAMES[got].seq;
            }
            got++;
        }
    }
    CHECK(got == VEC_COUNT(VEC_STREAM_FRAMES), "%zu frames", got);
    CHECK(order_ok, "frames differ from the vector's");
    CHECK(d.dropped == VEC_STREAM_DROPPED, "%u dropped, expected %u", (unsigned)d.dropped,
          (unsigned)VEC_STREAM_DROPPED);
    uint32_t sum = 0;
    for (int r = 0; r < PROTO_DROP_COUNT; r++) {
        sum += d.drops[r];
    }
    CHECK(sum == d.dropped, "per-reason counters sum to %u", (unsigned)sum);
}

static void test_overrun_boundary(void)
{
    /* 65 bytes before a zero are a frame's worth (MAX_FRAME - 1); 66 are an overrun. */
    begin_case("overrun boundary");
    for (size_t n = 60; n <= 70; n++) {
        proto_decoder_t d;
        proto_decoder_init(&d, PROTO_RX_BOARD);
        proto_frame_t f;
        for (size_t i = 0; i < n; i++) {
            (void)proto_decoder_feed(&d, 0x41, &f);
        }
        (void)proto_decoder_feed(&d, 0x00, &f);
        uint32_t overruns = d.drops[PROTO_DROP_OVERRUN];
        CHECK(overruns == (n > 65u ? 1u : 0u) && d.dropped == 1u, "%zu bytes: %u overruns", n,
              (unsigned)overruns);
    }
    /* A largest legal frame: 58-byte body, 64-byte payload, 65 encoded bytes. */
    begin_case("largest frame");
    uint8_t body[PROTO_MAX_BODY];
    for (size_t i = 0; i < sizeof body; i++) {
        body[i] = (uint8_t)(i + 1u);
    }
    uint8_t wire[PROTO_MAX_FRAME + 4];
    size_t n = proto_frame_encode(0x7E, 1, body, sizeof body, wire, sizeof wire);
    CHECK(n == PROTO_MAX_FRAME, "%zu bytes", n);
    CHECK(proto_frame_encode(0x7E, 1, body, sizeof body + 1u, wire, sizeof wire) == 0u,
          "a 59-byte body is refused");
    proto_decoder_t d;
    proto_decoder_init(&d, PROTO_RX_BOARD);
    proto_frame_t f;
    int frames, drops;
    feed(&d, wire, n, &frames, &drops, &f);
    CHECK(drops == 1 && d.drops[PROTO_DROP_TYPE] == 1u, "unknown type, not an overrun");
    /* Empty frames are neither frames nor drops. */
    begin_case("empty frames");
    proto_decoder_init(&d, PROTO_RX_BOARD);
    feed(&d, (const uint8_t *)"\x00\x00\x00", 3, &frames, &drops, &f);
    CHECK(frames == 0 && drops == 0 && d.dropped == 0u, "empty frames counted");
    /* Lost frames by the sender's seq, wrapping at 65535. */
    begin_case("seq gaps");
    proto_decoder_init(&d, PROTO_RX_BOARD);
    uint16_t seqs[] = {10, 11, 13, 65535, 0};
    for (size_t i = 0; i < 5; i++) {
        uint8_t cmd[PROTO_COMMAND_LEN] = {0, 0, 0, 0, 0};
        n = proto_frame_encode(PROTO_COMMAND, seqs[i], cmd, sizeof cmd, wire, sizeof wire);
        feed(&d, wire, n, &frames, &drops, &f);
    }
    CHECK(d.accepted == 5u && d.seq_gaps == 1u + 65521u, "gaps %u", (unsigned)d.seq_gaps);
}

static void test_unpack_lengths(void)
{
    begin_case("unpack lengths");
    uint8_t body[PROTO_MAX_BODY] = {0};
    proto_telemetry_t tm;
    proto_command_t cmd;
    proto_config_t cfg;
    proto_config_ack_t ack;
    proto_info_t info;
    proto_sim_truth_t truth;
    proto_sim_reset_t reset;
    for (size_t len = 0; len <= PROTO_MAX_BODY; len++) {
        CHECK(proto_unpack_telemetry(body, len, &tm) == (len == PROTO_TELEMETRY_LEN), "%zu", len);
        CHECK(proto_unpack_command(body, len, &cmd) == (len == PROTO_COMMAND_LEN), "%zu", len);
        CHECK(proto_unpack_config(body, len, &cfg) == (len == PROTO_CONFIG_LEN), "%zu", len);
        CHECK(proto_unpack_config_ack(body, len, &ack) == (len == PROTO_CONFIG_ACK_LEN), "%zu",
              len);
        CHECK(proto_unpack_info(body, len, &info) == (len == PROTO_INFO_LEN), "%zu", len);
        CHECK(proto_unpack_sim_truth(body, len, &truth) == (len == PROTO_SIM_TRUTH_LEN), "%zu",
              len);
        CHECK(proto_unpack_sim_reset(body, len, &reset) == (len == PROTO_SIM_RESET_LEN), "%zu",
              len);
    }
}

int main(void)
{
    test_crc();
    test_cobs();
    test_frames();
    test_bad_frames();
    test_stream();
    test_overrun_boundary();
    test_unpack_lengths();
    return finish("test_protocol");
}

/*
 * The serial protocol, version 1: framing, receiver and body layouts (docs/protocol.md).
 */
#include "protocol.h"

#include <string.h>

/* f32 is IEEE 754 binary32 (section 1); the packers copy its bits. */
typedef char proto_float_is_32_bits[(sizeof(float) == 4) ? 1 : -1];

/* ------------------------------------------------------------------------------------------ */
/* Little-endian fields (section 1: "All multi-byte fields are little-endian"). */

void proto_put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

void proto_put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)(v >> 24);
}

void proto_put_f32(uint8_t *p, float v)
{
    uint32_t bits;
    memcpy(&bits, &v, sizeof bits);
    proto_put_u32(p, bits);
}

uint16_t proto_get_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | ((uint16_t)p[1] << 8));
}

uint32_t proto_get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

float proto_get_f32(const uint8_t *p)
{
    uint32_t bits = proto_get_u32(p);
    float v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

/* Two's complement (section 1) without implementation-defined conversions. */
static int16_t to_i16(uint16_t v)
{
    return (v & 0x8000u) ? (int16_t)(-(int32_t)(uint16_t)(~v) - 1) : (int16_t)v;
}

static int32_t to_i32(uint32_t v)
{
    return (v & 0x80000000u) ? (int32_t)(-(int64_t)(uint32_t)(~v) - 1) : (int32_t)v;
}

/* ------------------------------------------------------------------------------------------ */
/* Section 1: CRC-16/CCITT-FALSE, table driven (a frame's CRC is computed in the UART's
 * receive interrupt, where the bitwise loop would take several byte times at 921600 baud). */

static const uint16_t crc_table[256] = {
    0x0000, 0x1021, 0x2042, 0x3063, 0x4084, 0x50A5, 0x60C6, 0x70E7, 0x8108, 0x9129, 0xA14A,
    0xB16B, 0xC18C, 0xD1AD, 0xE1CE, 0xF1EF, 0x1231, 0x0210, 0x3273, 0x2252, 0x52B5, 0x4294,
    0x72F7, 0x62D6, 0x9339, 0x8318, 0xB37B, 0xA35A, 0xD3BD, 0xC39C, 0xF3FF, 0xE3DE, 0x2462,
    0x3443, 0x0420, 0x1401, 0x64E6, 0x74C7, 0x44A4, 0x5485, 0xA56A, 0xB54B, 0x8528, 0x9509,
    0xE5EE, 0xF5CF, 0xC5AC, 0xD58D, 0x3653, 0x2672, 0x1611, 0x0630, 0x76D7, 0x66F6, 0x5695,
    0x46B4, 0xB75B, 0xA77A, 0x9719, 0x8738, 0xF7DF, 0xE7FE, 0xD79D, 0xC7BC, 0x48C4, 0x58E5,
    0x6886, 0x78A7, 0x0840, 0x1861, 0x2802, 0x3823, 0xC9CC, 0xD9ED, 0xE98E, 0xF9AF, 0x8948,
    0x9969, 0xA90A, 0xB92B, 0x5AF5, 0x4AD4, 0x7AB7, 0x6A96, 0x1A71, 0x0A50, 0x3A33, 0x2A12,
    0xDBFD, 0xCBDC, 0xFBBF, 0xEB9E, 0x9B79, 0x8B58, 0xBB3B, 0xAB1A, 0x6CA6, 0x7C87, 0x4CE4,
    0x5CC5, 0x2C22, 0x3C03, 0x0C60, 0x1C41, 0xEDAE, 0xFD8F, 0xCDEC, 0xDDCD, 0xAD2A, 0xBD0B,
    0x8D68, 0x9D49, 0x7E97, 0x6EB6, 0x5ED5, 0x4EF4, 0x3E13, 0x2E32, 0x1E51, 0x0E70, 0xFF9F,
    0xEFBE, 0xDFDD, 0xCFFC, 0xBF1B, 0xAF3A, 0x9F59, 0x8F78, 0x9188, 0x81A9, 0xB1CA, 0xA1EB,
    0xD10C, 0xC12D, 0xF14E, 0xE16F, 0x1080, 0x00A1, 0x30C2, 0x20E3, 0x5004, 0x4025, 0x7046,
    0x6067, 0x83B9, 0x9398, 0xA3FB, 0xB3DA, 0xC33D, 0xD31C, 0xE37F, 0xF35E, 0x02B1, 0x1290,
    0x22F3, 0x32D2, 0x4235, 0x5214, 0x6277, 0x7256, 0xB5EA, 0xA5CB, 0x95A8, 0x8589, 0xF56E,
    0xE54F, 0xD52C, 0xC50D, 0x34E2, 0x24C3, 0x14A0, 0x0481, 0x7466, 0x6447, 0x5424, 0x4405,
    0xA7DB, 0xB7FA, 0x8799, 0x97B8, 0xE75F, 0xF77E, 0xC71D, 0xD73C, 0x26D3, 0x36F2, 0x0691,
    0x16B0, 0x6657, 0x7676, 0x4615, 0x5634, 0xD94C, 0xC96D, 0xF90E, 0xE92F, 0x99C8, 0x89E9,
    0xB98A, 0xA9AB, 0x5844, 0x4865, 0x7806, 0x6827, 0x18C0, 0x08E1, 0x3882, 0x28A3, 0xCB7D,
    0xDB5C, 0xEB3F, 0xFB1E, 0x8BF9, 0x9BD8, 0xABBB, 0xBB9A, 0x4A75, 0x5A54, 0x6A37, 0x7A16,
    0x0AF1, 0x1AD0, 0x2AB3, 0x3A92, 0xFD2E, 0xED0F, 0xDD6C, 0xCD4D, 0xBDAA, 0xAD8B, 0x9DE8,
    0x8DC9, 0x7C26, 0x6C07, 0x5C64, 0x4C45, 0x3CA2, 0x2C83, 0x1CE0, 0x0CC1, 0xEF1F, 0xFF3E,
    0xCF5D, 0xDF7C, 0xAF9B, 0xBFBA, 0x8FD9, 0x9FF8, 0x6E17, 0x7E36, 0x4E55, 0x5E74, 0x2E93,
    0x3EB2, 0x0ED1, 0x1EF0,
};

uint16_t proto_crc16(const uint8_t *data, size_t len)
{
    uint16_t crc = 0xFFFFu;
    for (size_t i = 0; i < len; i++) {
        crc = (uint16_t)((crc << 8) ^ crc_table[((crc >> 8) ^ data[i]) & 0xFFu]);
    }
    return crc;
}

/* ------------------------------------------------------------------------------------------ */
/* Section 1: COBS (Cheshire and Baker 1999). */

size_t proto_cobs_encode(const uint8_t *in, size_t len, uint8_t *out, size_t out_cap)
{
    size_t code_at = 0; /* where the current block's code byte goes */
    size_t w = 1;       /* next write position */
    uint8_t code = 1;   /* 1 + bytes in the current block */
    if (out_cap < 1u) {
        return 0;
    }
    for (size_t i = 0; i < len; i++) {
        if (in[i] == 0u) {
            out[code_at] = code;
            code_at = w;
            if (w >= out_cap) {
                return 0;
            }
            w++;
            code = 1;
            continue;
        }
        if (w >= out_cap) {
            return 0;
        }
        out[w++] = in[i];
        code++;
        if (code == 0xFFu) {
            /* A full block of 254 non-zero bytes: no implied zero after it, and no code
             * byte after it either if the data ends there (the common convention, that of
             * the vectors and of the cobs package). */
            out[code_at] = code;
            if (i + 1u == len) {
                return w;
            }
            code_at = w;
            if (w >= out_cap) {
                return 0;
            }
            w++;
            code = 1;
        }
    }
    out[code_at] = code;
    return w;
}

bool proto_cobs_decode(const uint8_t *in, size_t len, uint8_t *out, size_t out_cap,
                       size_t *out_len)
{
    size_t r = 0;
    size_t w = 0;
    while (r < len) {
        uint8_t code = in[r++];
        if (code == 0u) {
            return false; /* a zero inside an encoding */
        }
        size_t run = (size_t)code - 1u;
        if (run > len - r) {
            return false; /* the code byte points past the end */
        }
        if (run > out_cap - w) {
            return false;
        }
        for (size_t k = 0; k < run; k++) {
            uint8_t b = in[r++];
            if (b == 0u) {
                return false;
            }
            out[w++] = b;
        }
        if (code != 0xFFu && r < len) {
            if (w >= out_cap) {
                return false;
            }
            out[w++] = 0u;
        }
    }
    *out_len = w;
    return true;
}

/* ------------------------------------------------------------------------------------------ */
/* Section 1: payload = version type seq body crc; wire = COBS(payload) 0x00. */

size_t proto_frame_encode_version(uint8_t version, uint8_t type, uint16_t seq,
                                  const uint8_t *body, size_t body_len, uint8_t *out,
                                  size_t out_cap)
{
    uint8_t payload[PROTO_MAX_PAYLOAD];
    if (body_len > PROTO_MAX_BODY || (body_len > 0u && body == NULL)) {
        return 0;
    }
    payload[0] = version;
    payload[1] = type;
    proto_put_u16(&payload[2], seq);
    if (body_len > 0u) {
        memcpy(&payload[PROTO_HEADER_LEN], body, body_len);
    }
    size_t n = PROTO_HEADER_LEN + body_len;
    proto_put_u16(&payload[n], proto_crc16(payload, n));
    n += PROTO_CRC_LEN;
    if (out_cap < 2u) {
        return 0;
    }
    size_t enc = proto_cobs_encode(payload, n, out, out_cap - 1u);
    if (enc == 0u) {
        return 0;
    }
    out[enc] = 0u;
    return enc + 1u;
}

size_t proto_frame_encode(uint8_t type, uint16_t seq, const uint8_t *body, size_t body_len,
                          uint8_t *out, size_t out_cap)
{
    return proto_frame_encode_version((uint8_t)PROTO_VERSION, type, seq, body, body_len, out,
                                      out_cap);
}

/* ------------------------------------------------------------------------------------------ */
/* Section 2: frame types and body layouts. */

int proto_body_len(uint8_t type)
{
    switch (type) {
    case PROTO_TELEMETRY: return (int)PROTO_TELEMETRY_LEN;
    case PROTO_COMMAND: return (int)PROTO_COMMAND_LEN;
    case PROTO_CONFIG: return (int)PROTO_CONFIG_LEN;
    case PROTO_CONFIG_ACK: return (int)PROTO_CONFIG_ACK_LEN;
    case PROTO_INFO: return (int)PROTO_INFO_LEN;
    case PROTO_INFO_REQUEST: return (int)PROTO_INFO_REQUEST_LEN;
    case PROTO_SIM_TRUTH: return (int)PROTO_SIM_TRUTH_LEN;
    case PROTO_SIM_RESET: return (int)PROTO_SIM_RESET_LEN;
    default: return -1;
    }
}

bool proto_type_accepted(enum proto_direction direction, uint8_t type)
{
    switch (direction) {
    case PROTO_RX_BOARD:
        return type == PROTO_COMMAND || type == PROTO_CONFIG || type == PROTO_INFO_REQUEST;
    case PROTO_RX_SIM_BOARD:
        return type == PROTO_COMMAND || type == PROTO_CONFIG || type == PROTO_INFO_REQUEST ||
               type == PROTO_SIM_RESET;
    case PROTO_RX_HOST:
        return type == PROTO_TELEMETRY || type == PROTO_CONFIG_ACK || type == PROTO_INFO ||
               type == PROTO_SIM_TRUTH;
    default:
        return false;
    }
}

size_t proto_pack_telemetry(const proto_telemetry_t *m, uint8_t *body)
{
    proto_put_u32(&body[0], m->t_us);
    proto_put_u32(&body[4], (uint32_t)m->counts[0]);
    proto_put_u32(&body[8], (uint32_t)m->counts[1]);
    proto_put_u16(&body[12], (uint16_t)m->current_ma[0]);
    proto_put_u16(&body[14], (uint16_t)m->current_ma[1]);
    proto_put_u16(&body[16], m->supply_mv);
    proto_put_u16(&body[18], (uint16_t)m->duty[0]);
    proto_put_u16(&body[20], (uint16_t)m->duty[1]);
    proto_put_u16(&body[22], m->status);
    proto_put_u16(&body[24], m->last_cmd_seq);
    proto_put_u16(&body[26], m->rx_bad);
    return PROTO_TELEMETRY_LEN;
}

bool proto_unpack_telemetry(const uint8_t *body, size_t len, proto_telemetry_t *m)
{
    if (len != PROTO_TELEMETRY_LEN) {
        return false;
    }
    m->t_us = proto_get_u32(&body[0]);
    m->counts[0] = to_i32(proto_get_u32(&body[4]));
    m->counts[1] = to_i32(proto_get_u32(&body[8]));
    m->current_ma[0] = to_i16(proto_get_u16(&body[12]));
    m->current_ma[1] = to_i16(proto_get_u16(&body[14]));
    m->supply_mv = proto_get_u16(&body[16]);
    m->duty[0] = to_i16(proto_get_u16(&body[18]));
    m->duty[1] = to_i16(proto_get_u16(&body[20]));
    m->status = proto_get_u16(&body[22]);
    m->last_cmd_seq = proto_get_u16(&body[24]);
    m->rx_bad = proto_get_u16(&body[26]);
    return true;
}

size_t proto_pack_command(const proto_command_t *m, uint8_t *body)
{
    body[0] = m->flags;
    proto_put_u16(&body[1], (uint16_t)m->duty[0]);
    proto_put_u16(&body[3], (uint16_t)m->duty[1]);
    return PROTO_COMMAND_LEN;
}

bool proto_unpack_command(const uint8_t *body, size_t len, proto_command_t *m)
{
    if (len != PROTO_COMMAND_LEN) {
        return false;
    }
    m->flags = body[0];
    m->duty[0] = to_i16(proto_get_u16(&body[1]));
    m->duty[1] = to_i16(proto_get_u16(&body[3]));
    return true;
}

static void put_config(uint8_t *p, const proto_config_t *c)
{
    proto_put_u16(&p[0], c->period_us);
    proto_put_u16(&p[2], c->watchdog_ms);
    proto_put_u16(&p[4], c->duty_limit);
    proto_put_u16(&p[6], c->current_limit_ma);
}

static void get_config(const uint8_t *p, proto_config_t *c)
{
    c->period_us = proto_get_u16(&p[0]);
    c->watchdog_ms = proto_get_u16(&p[2]);
    c->duty_limit = proto_get_u16(&p[4]);
    c->current_limit_ma = proto_get_u16(&p[6]);
}

size_t proto_pack_config(const proto_config_t *m, uint8_t *body)
{
    put_config(body, m);
    return PROTO_CONFIG_LEN;
}

bool proto_unpack_config(const uint8_t *body, size_t len, proto_config_t *m)
{
    if (len != PROTO_CONFIG_LEN) {
        return false;
    }
    get_config(body, m);
    return true;
}

size_t proto_pack_config_ack(const proto_config_ack_t *m, uint8_t *body)
{
    body[0] = m->result;
    body[1] = m->field;
    put_config(&body[2], &m->config);
    return PROTO_CONFIG_ACK_LEN;
}

bool proto_unpack_config_ack(const uint8_t *body, size_t len, proto_config_ack_t *m)
{
    if (len != PROTO_CONFIG_ACK_LEN) {
        return false;
    }
    m->result = body[0];
    m->field = body[1];
    get_config(&body[2], &m->config);
    return true;
}

size_t proto_pack_info(const proto_info_t *m, uint8_t *body)
{
    body[0] = m->protocol;
    body[1] = m->fw_major;
    body[2] = m->fw_minor;
    body[3] = m->fw_patch;
    body[4] = m->variant;
    put_config(&body[5], &m->config);
    return PROTO_INFO_LEN;
}

bool proto_unpack_info(const uint8_t *body, size_t len, proto_info_t *m)
{
    if (len != PROTO_INFO_LEN) {
        return false;
    }
    m->protocol = body[0];
    m->fw_major = body[1];
    m->fw_minor = body[2];
    m->fw_patch = body[3];
    m->variant = body[4];
    get_config(&body[5], &m->config);
    return true;
}

size_t proto_pack_sim_truth(const proto_sim_truth_t *m, uint8_t *body)
{
    proto_put_u32(&body[0], m->t_us);
    proto_put_f32(&body[4], m->q[0]);
    proto_put_f32(&body[8], m->q[1]);
    proto_put_f32(&body[12], m->qd[0]);
    proto_put_f32(&body[16], m->qd[1]);
    proto_put_f32(&body[20], m->tau[0]);
    proto_put_f32(&body[24], m->tau[1]);
    return PROTO_SIM_TRUTH_LEN;
}

bool proto_unpack_sim_truth(const uint8_t *body, size_t len, proto_sim_truth_t *m)
{
    if (len != PROTO_SIM_TRUTH_LEN) {
        return false;
    }
    m->t_us = proto_get_u32(&body[0]);
    m->q[0] = proto_get_f32(&body[4]);
    m->q[1] = proto_get_f32(&body[8]);
    m->qd[0] = proto_get_f32(&body[12]);
    m->qd[1] = proto_get_f32(&body[16]);
    m->tau[0] = proto_get_f32(&body[20]);
    m->tau[1] = proto_get_f32(&body[24]);
    return true;
}

size_t proto_pack_sim_reset(const proto_sim_reset_t *m, uint8_t *body)
{
    proto_put_f32(&body[0], m->q[0]);
    proto_put_f32(&body[4], m->q[1]);
    return PROTO_SIM_RESET_LEN;
}

bool proto_unpack_sim_reset(const uint8_t *body, size_t len, proto_sim_reset_t *m)
{
    if (len != PROTO_SIM_RESET_LEN) {
        return false;
    }
    m->q[0] = proto_get_f32(&body[0]);
    m->q[1] = proto_get_f32(&body[4]);
    return true;
}

/* ------------------------------------------------------------------------------------------ */
/* Section 1, "Receiving": accumulate up to a zero, then check in the table's order. */

void proto_decoder_init(proto_decoder_t *d, enum proto_direction direction)
{
    memset(d, 0, sizeof *d);
    d->direction = (uint8_t)direction;
}

const char *proto_drop_name(enum proto_drop reason)
{
    static const char *const names[PROTO_DROP_COUNT] = {
        "overrun", "cobs", "short", "crc", "version", "type", "length",
    };
    return ((unsigned)reason < (unsigned)PROTO_DROP_COUNT) ? names[reason] : "?";
}

static enum proto_rx_result drop(proto_decoder_t *d, enum proto_drop reason)
{
    d->drops[reason]++;
    d->dropped++;
    d->last_drop = (uint8_t)reason;
    return PROTO_RX_DROPPED;
}

enum proto_rx_result proto_decoder_feed(proto_decoder_t *d, uint8_t byte, proto_frame_t *frame)
{
    if (byte != 0u) {
        if (d->overrun) {
            return PROTO_RX_NONE; /* discarding up to the next zero */
        }
        if (d->len >= PROTO_MAX_ENCODED) {
            d->overrun = true; /* more than 65 bytes before a zero */
            return PROTO_RX_NONE;
        }
        d->buf[d->len++] = byte;
        return PROTO_RX_NONE;
    }

    /* A zero ends the frame; the buffer restarts whatever the outcome. */
    bool overrun = d->overrun;
    size_t n = d->len;
    d->overrun = false;
    d->len = 0;
    if (overrun) {
        return drop(d, PROTO_DROP_OVERRUN);
    }
    if (n == 0u) {
        return PROTO_RX_NONE; /* an empty frame: ignored and not counted */
    }

    uint8_t payload[PROTO_MAX_PAYLOAD];
    size_t plen = 0;
    if (!proto_cobs_decode(d->buf, n, payload, sizeof payload, &plen)) {
        return drop(d, PROTO_DROP_COBS);
    }
    if (plen < PROTO_MIN_PAYLOAD) {
        return drop(d, PROTO_DROP_SHORT);
    }
    size_t covered = plen - PROTO_CRC_LEN;
    if (proto_crc16(payload, covered) != proto_get_u16(&payload[covered])) {
        return drop(d, PROTO_DROP_CRC);
    }
    if (payload[0] != PROTO_VERSION) {
        return drop(d, PROTO_DROP_VERSION);
    }
    uint8_t type = payload[1];
    if (!proto_type_accepted((enum proto_direction)d->direction, type)) {
        return drop(d, PROTO_DROP_TYPE);
    }
    size_t body_len = covered - PROTO_HEADER_LEN;
    int expected = proto_body_len(type);
    if (expected < 0 || body_len != (size_t)expected || body_len > PROTO_MAX_BODY) {
        return drop(d, PROTO_DROP_LENGTH);
    }

    uint16_t seq = proto_get_u16(&payload[2]);
    if (d->have_seq) {
        d->seq_gaps += (uint16_t)(seq - d->last_seq - 1u);
    }
    d->have_seq = true;
    d->last_seq = seq;
    d->accepted++;
    frame->version = payload[0];
    frame->type = type;
    frame->seq = seq;
    frame->body_len = (uint8_t)body_len;
    if (body_len > 0u) {
        memcpy(frame->body, &payload[PROTO_HEADER_LEN], body_len);
    }
    return PROTO_RX_FRAME;
}

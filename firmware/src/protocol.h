/*
 * The serial protocol between the host and the board, version 1 (docs/protocol.md).
 *
 * Portable C99, no hardware dependency and no dynamic memory: COBS framing and
 * CRC-16/CCITT-FALSE (section 1), a byte-at-a-time receiver with one drop counter per reason
 * (section 1, "Receiving"), and the body layouts of every frame type (section 2), packed and
 * unpacked field by field in little-endian order so that the code does not depend on the
 * compiler's struct layout or on the host's byte order.
 *
 * Every function that writes into a buffer takes its capacity and fails (returns 0 or false)
 * rather than write past it; the receiver cannot be driven out of bounds by any byte sequence.
 */
#ifndef SOLARTRACK_PROTOCOL_H
#define SOLARTRACK_PROTOCOL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Section 1: framing. */
#define PROTO_VERSION 1u
#define PROTO_HEADER_LEN 4u   /* version:u8 type:u8 seq:u16 */
#define PROTO_CRC_LEN 2u
#define PROTO_MIN_PAYLOAD (PROTO_HEADER_LEN + PROTO_CRC_LEN) /* 6 */
#define PROTO_MAX_BODY 58u
#define PROTO_MAX_PAYLOAD 64u /* MAX_PAYLOAD */
#define PROTO_MAX_FRAME 66u   /* MAX_FRAME: COBS(payload) plus the 0x00 delimiter */
#define PROTO_MAX_ENCODED (PROTO_MAX_FRAME - 1u) /* 65 bytes may precede a zero */

/* Section 2: frame types. */
enum proto_type {
    PROTO_TELEMETRY = 0x01,
    PROTO_COMMAND = 0x02,
    PROTO_CONFIG = 0x03,
    PROTO_CONFIG_ACK = 0x04,
    PROTO_INFO = 0x05,
    PROTO_INFO_REQUEST = 0x06,
    PROTO_SIM_TRUTH = 0x10,
    PROTO_SIM_RESET = 0x11
};

/* Section 2: body lengths. */
#define PROTO_TELEMETRY_LEN 28u
#define PROTO_COMMAND_LEN 5u
#define PROTO_CONFIG_LEN 8u
#define PROTO_CONFIG_ACK_LEN 10u
#define PROTO_INFO_LEN 13u
#define PROTO_INFO_REQUEST_LEN 0u
#define PROTO_SIM_TRUTH_LEN 28u
#define PROTO_SIM_RESET_LEN 8u

/* Section 2, COMMAND.flags: ENABLE, CLEAR_FAULTS and CURRENT (setpoints are motor currents
 * in 0.1 mA instead of duties in 1e-4; both in [-10000, 10000]). */
#define PROTO_FLAG_ENABLE 0x01u
#define PROTO_FLAG_CLEAR_FAULTS 0x02u
#define PROTO_FLAG_CURRENT 0x04u
#define PROTO_FLAGS_KNOWN (PROTO_FLAG_ENABLE | PROTO_FLAG_CLEAR_FAULTS | PROTO_FLAG_CURRENT)
#define PROTO_CURRENT_UNIT_A 1.0e-4 /* a CURRENT setpoint's unit, 0.1 mA */

/* Section 2, status flags (TELEMETRY.status). */
#define PROTO_ST_ENABLED 0x0001u
#define PROTO_ST_WATCHDOG 0x0002u
#define PROTO_ST_OVERCURRENT 0x0004u
#define PROTO_ST_DRIVER_FAULT 0x0008u
#define PROTO_ST_SUPPLY_LOW 0x0010u
#define PROTO_ST_NO_COMMAND 0x0020u
#define PROTO_ST_RESET 0x0040u
#define PROTO_ST_CMD_REJECTED 0x0080u
#define PROTO_ST_SIMULATED 0x0100u
#define PROTO_ST_CURRENT_MODE 0x0200u
#define PROTO_ST_FAULTS (PROTO_ST_WATCHDOG | PROTO_ST_OVERCURRENT | PROTO_ST_DRIVER_FAULT)

/* Section 2, CONFIG_ACK.result and .field. */
#define PROTO_CFG_OK 0u
#define PROTO_CFG_OUT_OF_RANGE 1u
#define PROTO_CFG_BUSY 2u
#define PROTO_CFG_NO_FIELD 0xFFu

/* Section 2, INFO.variant. */
#define PROTO_VARIANT_HARDWARE 0u
#define PROTO_VARIANT_QEMU 1u
#define PROTO_VARIANT_VIRTUAL 2u

/* Section 2: the configuration block of CONFIG, CONFIG_ACK and INFO, with its ranges. */
typedef struct {
    uint16_t period_us;        /* 250..10000, default 1000 */
    uint16_t watchdog_ms;      /* 1..1000, default 5 */
    uint16_t duty_limit;       /* 0..10000, default 10000 */
    uint16_t current_limit_ma; /* 0..30000, default 0 (check off) */
} proto_config_t;

#define PROTO_PERIOD_US_MIN 250u
#define PROTO_PERIOD_US_MAX 10000u
#define PROTO_WATCHDOG_MS_MIN 1u
#define PROTO_WATCHDOG_MS_MAX 1000u
#define PROTO_DUTY_LIMIT_MAX 10000u
#define PROTO_CURRENT_LIMIT_MAX 30000u
#define PROTO_DUTY_MAX 10000 /* setpoint range, duty 1e-4 or current 0.1 mA */
#define PROTO_CONFIG_FIELDS 4u

typedef struct {
    uint32_t t_us;
    int32_t counts[2];
    int16_t current_ma[2];
    uint16_t supply_mv;
    int16_t duty[2];
    uint16_t status;
    uint16_t last_cmd_seq;
    uint16_t rx_bad;
} proto_telemetry_t;

typedef struct {
    uint8_t flags;
    int16_t duty[2]; /* setpoints: duties, or with PROTO_FLAG_CURRENT currents */
} proto_command_t;

typedef struct {
    uint8_t result;
    uint8_t field;
    proto_config_t config;
} proto_config_ack_t;

typedef struct {
    uint8_t protocol;
    uint8_t fw_major;
    uint8_t fw_minor;
    uint8_t fw_patch;
    uint8_t variant;
    proto_config_t config;
} proto_info_t;

typedef struct {
    uint32_t t_us;
    float q[2];
    float qd[2];
    float tau[2];
} proto_sim_truth_t;

typedef struct {
    float q[2];
} proto_sim_reset_t;

/* A frame as the receiver hands it over: header fields and the body (CRC already checked). */
typedef struct {
    uint8_t version;
    uint8_t type;
    uint16_t seq;
    uint8_t body_len;
    uint8_t body[PROTO_MAX_BODY];
} proto_frame_t;

/* CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final XOR (section 1). */
uint16_t proto_crc16(const uint8_t *data, size_t len);

/*
 * COBS (section 1). proto_cobs_encode writes COBS(in) without a delimiter and returns its
 * length, or 0 if it does not fit in out_cap (a valid encoding is never empty).
 * proto_cobs_decode returns false if `in` is not a valid encoding (a zero byte, or a code byte
 * pointing past the end) or if the result does not fit; *out_len gets the decoded length.
 */
size_t proto_cobs_encode(const uint8_t *in, size_t len, uint8_t *out, size_t out_cap);
bool proto_cobs_decode(const uint8_t *in, size_t len, uint8_t *out, size_t out_cap,
                       size_t *out_len);

/*
 * Build a complete wire frame: COBS(version type seq body crc) 0x00. Returns the number of
 * bytes written, or 0 if body_len > PROTO_MAX_BODY or the frame does not fit in out_cap.
 * out_cap >= PROTO_MAX_FRAME always suffices.
 */
size_t proto_frame_encode(uint8_t type, uint16_t seq, const uint8_t *body, size_t body_len,
                          uint8_t *out, size_t out_cap);
/* The same with an explicit version byte (tests build frames of other versions with it). */
size_t proto_frame_encode_version(uint8_t version, uint8_t type, uint16_t seq,
                                  const uint8_t *body, size_t body_len, uint8_t *out,
                                  size_t out_cap);

/* Body length of a type (section 2), or -1 for a type not in the table. */
int proto_body_len(uint8_t type);

/*
 * Body packers: write exactly the type's body length into `body` (which must hold it) and
 * return that length. Unpackers read exactly that many bytes; they return false if len is
 * not the type's body length.
 */
size_t proto_pack_telemetry(const proto_telemetry_t *m, uint8_t *body);
size_t proto_pack_command(const proto_command_t *m, uint8_t *body);
size_t proto_pack_config(const proto_config_t *m, uint8_t *body);
size_t proto_pack_config_ack(const proto_config_ack_t *m, uint8_t *body);
size_t proto_pack_info(const proto_info_t *m, uint8_t *body);
size_t proto_pack_sim_truth(const proto_sim_truth_t *m, uint8_t *body);
size_t proto_pack_sim_reset(const proto_sim_reset_t *m, uint8_t *body);
bool proto_unpack_telemetry(const uint8_t *body, size_t len, proto_telemetry_t *m);
bool proto_unpack_command(const uint8_t *body, size_t len, proto_command_t *m);
bool proto_unpack_config(const uint8_t *body, size_t len, proto_config_t *m);
bool proto_unpack_config_ack(const uint8_t *body, size_t len, proto_config_ack_t *m);
bool proto_unpack_info(const uint8_t *body, size_t len, proto_info_t *m);
bool proto_unpack_sim_truth(const uint8_t *body, size_t len, proto_sim_truth_t *m);
bool proto_unpack_sim_reset(const uint8_t *body, size_t len, proto_sim_reset_t *m);

/* Section 1, "Receiving": the reasons, in the order they are checked. */
enum proto_drop {
    PROTO_DROP_OVERRUN = 0,
    PROTO_DROP_COBS,
    PROTO_DROP_SHORT,
    PROTO_DROP_CRC,
    PROTO_DROP_VERSION,
    PROTO_DROP_TYPE,
    PROTO_DROP_LENGTH,
    PROTO_DROP_COUNT
};

/* Which frame types a receiver accepts ("the table below for this direction", section 1). */
enum proto_direction {
    PROTO_RX_BOARD = 0,     /* a real board: COMMAND, CONFIG, INFO_REQUEST */
    PROTO_RX_SIM_BOARD = 1, /* a simulated board: also SIM_RESET */
    PROTO_RX_HOST = 2       /* the host: TELEMETRY, CONFIG_ACK, INFO, SIM_TRUTH */
};

/* Result of feeding one byte. */
enum proto_rx_result {
    PROTO_RX_NONE = 0,  /* no frame ended (or an empty frame was ignored) */
    PROTO_RX_FRAME = 1, /* a well-formed frame is in *frame */
    PROTO_RX_DROPPED = 2 /* a frame ended and was dropped; last_drop says why */
};

typedef struct {
    uint8_t buf[PROTO_MAX_ENCODED];
    uint8_t len;       /* bytes buffered, <= PROTO_MAX_ENCODED */
    bool overrun;      /* more than PROTO_MAX_ENCODED bytes since the last zero */
    uint8_t direction; /* enum proto_direction */
    uint8_t last_drop; /* enum proto_drop of the last dropped frame */
    bool have_seq;
    uint16_t last_seq;
    uint32_t drops[PROTO_DROP_COUNT]; /* one counter per reason */
    uint32_t dropped;  /* all reasons together (TELEMETRY.rx_bad is its low 16 bits) */
    uint32_t accepted; /* well-formed frames handed over */
    uint32_t seq_gaps; /* frames lost according to the sender's seq (section 1, "seq") */
} proto_decoder_t;

void proto_decoder_init(proto_decoder_t *d, enum proto_direction direction);
/* Feed one byte; on PROTO_RX_FRAME the frame is written to *frame. */
enum proto_rx_result proto_decoder_feed(proto_decoder_t *d, uint8_t byte, proto_frame_t *frame);
/* Whether `type` is in the table for this direction. */
bool proto_type_accepted(enum proto_direction direction, uint8_t type);
/* Name of a drop reason as docs/protocol.md spells it ("overrun", "cobs", ...). */
const char *proto_drop_name(enum proto_drop reason);

/* Little-endian field access, exported for the board code and the tests. */
void proto_put_u16(uint8_t *p, uint16_t v);
void proto_put_u32(uint8_t *p, uint32_t v);
void proto_put_f32(uint8_t *p, float v);
uint16_t proto_get_u16(const uint8_t *p);
uint32_t proto_get_u32(const uint8_t *p);
float proto_get_f32(const uint8_t *p);

#ifdef __cplusplus
}
#endif

#endif /* SOLARTRACK_PROTOCOL_H */

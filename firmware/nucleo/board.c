/*
 * Hardware build: Nucleo-F411RE with two VNH5019 bridges, two quadrature encoders, current
 * sense and bus voltage (pin map in board_config.h and firmware/README.md).
 *
 * Contexts: USART2's interrupt (priority 0) receives bytes into the protocol decoder with
 * their arrival time and drains the transmit ring; the ADC's injected end of conversion
 * (priority 1), once per PWM period at the centre of the on-times, senses both motor
 * currents, runs the current loop of axes in current mode and sets the duties; TIM5's
 * channel 1 compare (priority 2) starts each control period: latch the encoders, the period's
 * mean current and duty, the bus voltage and the DIAG lines, then app_period
 * (docs/protocol.md section 2, TELEMETRY: latch, apply the current command, send). The main
 * loop only sleeps.
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "app.h"
#include "board_config.h"
#include "clock.h"
#include "protocol.h"
#include "stm32f4_regs.h"

/* Diagnostics a debugger can read (st-util / OpenOCD: `mdw` at &g_diag). */
typedef struct {
    uint32_t clock_timeouts; /* clock_info_t.timeouts */
    uint32_t uart_overruns;  /* bytes lost in the receive register */
    uint32_t late_periods;   /* periods skipped because one ran past the next start */
    uint32_t iwdg_reset;     /* 1 if the last reset came from the independent watchdog */
} board_diag_t;

volatile board_diag_t g_diag;
static app_t g_app;
static clock_info_t g_clock;
static volatile uint32_t g_period_us = 1000u;
static uint32_t g_pwm_top; /* TIM1 ARR: centre-aligned, one PWM period is 2 ARR counts */
static uint16_t g_enc_last[2];
static int32_t g_enc_count[2];
static uint8_t g_diag_low[2];
static volatile uint16_t g_vbus_raw; /* DMA target: the bus divider, converted continuously */

/* Shared between the period (writer of the setpoints) and the current loop (the rest);
 * accessed by the period with interrupts off. */
typedef struct {
    int16_t setpoint[2]; /* duties (1e-4) or currents (0.1 mA) */
    bool current;        /* setpoints are currents */
    float integral[2];   /* the PI's integral term, a duty fraction */
    float duty[2];       /* on the bridges now, a fraction in [-1, 1] */
    float duty_limit;    /* CONFIG.duty_limit as a fraction: bounds the loop's duty */
    float sum_duty[2];   /* sums over the control period, for TELEMETRY */
    float sum_ma[2];
    uint32_t samples;
} drive_t;

static volatile drive_t g_drive;

/* ------------------------------------------------------------------------------------------ */
/* GPIO */

static void gpio_config(uint32_t port, uint32_t pin, uint32_t mode, uint32_t pull, uint32_t af)
{
    uint32_t shift2 = 2u * pin;
    GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << shift2)) | (mode << shift2);
    GPIO_PUPDR(port) = (GPIO_PUPDR(port) & ~(3u << shift2)) | (pull << shift2);
    GPIO_OSPEEDR(port) = (GPIO_OSPEEDR(port) & ~(3u << shift2)) | (2u << shift2);
    uint32_t reg = pin >> 3;
    uint32_t shift4 = 4u * (pin & 7u);
    GPIO_AFR(port, reg) = (GPIO_AFR(port, reg) & ~(0xFu << shift4)) | (af << shift4);
}

static void gpio_write(uint32_t port, uint32_t pin, bool high)
{
    GPIO_BSRR(port) = high ? (1u << pin) : (1u << (pin + 16u));
}

static bool gpio_read(uint32_t port, uint32_t pin)
{
    return (GPIO_IDR(port) & (1u << pin)) != 0u;
}

/* Both half-bridges low on both axes (docs/protocol.md section 3: zero duty is the safe
 * state, the VNH5019's brake to ground), PWM pins driven low as plain outputs. */
static void bridges_safe(void)
{
    gpio_write(AZ_INA_PORT, AZ_INA_PIN, false);
    gpio_write(AZ_INB_PORT, AZ_INB_PIN, false);
    gpio_write(EL_INA_PORT, EL_INA_PIN, false);
    gpio_write(EL_INB_PORT, EL_INB_PIN, false);
    gpio_write(AZ_PWM_PORT, AZ_PWM_PIN, false);
    gpio_write(EL_PWM_PORT, EL_PWM_PIN, false);
    gpio_config(AZ_PWM_PORT, AZ_PWM_PIN, GPIO_MODE_OUTPUT, GPIO_PULL_NONE, 0u);
    gpio_config(EL_PWM_PORT, EL_PWM_PIN, GPIO_MODE_OUTPUT, GPIO_PULL_NONE, 0u);
}

/* Called by the start-up code's fault handler. */
void board_fault(void)
{
    bridges_safe();
}

static void gpio_init(void)
{
    RCC_AHB1ENR |= RCC_AHB1ENR_GPIOA | RCC_AHB1ENR_GPIOB | RCC_AHB1ENR_GPIOC;
    (void)RCC_AHB1ENR;
    /* Direction pins low before they become outputs: the bridges brake from the start. */
    gpio_write(AZ_INA_PORT, AZ_INA_PIN, false);
    gpio_write(AZ_INB_PORT, AZ_INB_PIN, false);
    gpio_write(EL_INA_PORT, EL_INA_PIN, false);
    gpio_write(EL_INB_PORT, EL_INB_PIN, false);
    gpio_config(AZ_INA_PORT, AZ_INA_PIN, GPIO_MODE_OUTPUT, GPIO_PULL_NONE, 0u);
    gpio_config(AZ_INB_PORT, AZ_INB_PIN, GPIO_MODE_OUTPUT, GPIO_PULL_NONE, 0u);
    gpio_config(EL_INA_PORT, EL_INA_PIN, GPIO_MODE_OUTPUT, GPIO_PULL_NONE, 0u);
    gpio_config(EL_INB_PORT, EL_INB_PIN, GPIO_MODE_OUTPUT, GPIO_PULL_NONE, 0u);
    bridges_safe();
    gpio_config(AZ_DIAG_PORT, AZ_DIAG_PIN, GPIO_MODE_INPUT, GPIO_PULL_UP, 0u);
    gpio_config(EL_DIAG_PORT, EL_DIAG_PIN, GPIO_MODE_INPUT, GPIO_PULL_UP, 0u);
    gpio_write(LED_PORT, LED_PIN, false);
    gpio_config(LED_PORT, LED_PIN, GPIO_MODE_OUTPUT, GPIO_PULL_NONE, 0u);
}

/* ------------------------------------------------------------------------------------------ */
/* PWM: TIM1, centre aligned, 20 kHz from the APB2 timer clock, preloaded compare registers;
 * CH4 (no pin) in PWM mode 2 with CCR4 = 1 makes TRGO rise at the counter's bottom, the
 * centre of both channels' on-times, and starts the ADC's injected current samples there. */

static void pwm_init(void)
{
    RCC_APB2ENR |= RCC_APB2ENR_TIM1;
    (void)RCC_APB2ENR;
    g_pwm_top = g_clock.tim_apb2_hz / (2u * PWM_HZ); /* 2500 at 100 MHz, 400 on the HSI */
    TIM_CR1(TIM1_BASE) = 0u;
    TIM_PSC(TIM1_BASE) = 0u;
    TIM_ARR(TIM1_BASE) = g_pwm_top;
    TIM_CCR1(TIM1_BASE) = 0u;
    TIM_CCR2(TIM1_BASE) = 0u;
    TIM_CCR4(TIM1_BASE) = 1u;
    TIM_CCMR1(TIM1_BASE) = TIM_CCMR1_OC1M_PWM1 | TIM_CCMR1_OC1PE | TIM_CCMR1_OC2M_PWM1 |
                           TIM_CCMR1_OC2PE;
    TIM_CCMR2(TIM1_BASE) = TIM_CCMR2_OC4M_PWM2 | TIM_CCMR2_OC4PE;
    TIM_CCER(TIM1_BASE) = TIM_CCER_CC1E | TIM_CCER_CC2E;
    TIM_CR2(TIM1_BASE) = TIM_CR2_MMS_OC4REF;
    TIM_EGR(TIM1_BASE) = TIM_EGR_UG;
    TIM_BDTR(TIM1_BASE) = TIM_BDTR_MOE;
    TIM_CR1(TIM1_BASE) = TIM_CR1_CMS_CENTER1 | TIM_CR1_ARPE | TIM_CR1_CEN;
    gpio_config(AZ_PWM_PORT, AZ_PWM_PIN, GPIO_MODE_AF, GPIO_PULL_NONE, PWM_AF);
    gpio_config(EL_PWM_PORT, EL_PWM_PIN, GPIO_MODE_AF, GPIO_PULL_NONE, PWM_AF);
}

/* Section 2, COMMAND: positive duty is INA high, INB low; zero duty brakes (both low). */
static void bridge_set(uint32_t ina_port, uint32_t ina_pin, uint32_t inb_port,
                       uint32_t inb_pin, volatile uint32_t *ccr, float duty)
{
    float mag = duty < 0.0f ? -duty : duty;
    uint32_t counts = (uint32_t)(mag * (float)g_pwm_top + 0.5f);
    if (counts > g_pwm_top) {
        counts = g_pwm_top;
    }
    if (counts == 0u) {
        *ccr = 0u;
        gpio_write(ina_port, ina_pin, false);
        gpio_write(inb_port, inb_pin, false);
        return;
    }
    gpio_write(ina_port, ina_pin, duty > 0.0f);
    gpio_write(inb_port, inb_pin, duty < 0.0f);
    *ccr = counts;
}

/* Called by the period with the setpoints for the period that starts now. */
static void apply_duty(void *ctx, const int16_t setpoint[2], bool current)
{
    (void)ctx;
    uint32_t primask = irq_save();
    for (size_t k = 0; k < 2u; k++) {
        if (current && !g_drive.current) {
            g_drive.integral[k] = g_drive.duty[k]; /* bumpless into the loop */
        }
        g_drive.setpoint[k] = setpoint[k];
    }
    g_drive.current = current;
    g_drive.duty_limit = (float)app_config(&g_app)->duty_limit / (float)PROTO_DUTY_MAX;
    irq_restore(primask);
}

static float clampf(float v, float lim)
{
    return v > lim ? lim : (v < -lim ? -lim : v);
}

/* VNH5019 CS is the magnitude of the high-side current (about 140 mV/A); the sign is the
 * direction the bridge drives (section 2, TELEMETRY.current_ma). */
static float current_a(uint32_t raw, float duty)
{
    float a = (float)raw * (ADC_VREF_MV / ADC_FULL_SCALE) / CS_MV_PER_A;
    return duty < 0.0f ? -a : a;
}

/* The current loop, once per PWM period (docs/protocol.md, "Two drive modes": "the board
 * closes a current loop on its current sense at the PWM rate ... duty_limit bounds the loop's
 * duty"). A PI whose zero cancels the motor's R / L pole; the integral is held while the
 * duty is at its bound (no wind-up). In duty mode the setpoint is the duty. */
void ADC_IRQHandler(void)
{
    if ((ADC_SR(ADC1_BASE) & ADC_SR_JEOC) == 0u) {
        return;
    }
    ADC_SR(ADC1_BASE) = ~ADC_SR_JEOC;
    static const float wc = 6.2831853f * CURRENT_CROSSOVER_HZ;
    static const float kp = wc * MOTOR_L_H / SUPPLY_NOMINAL_V;
    static const float ki_ts = wc * MOTOR_R_OHM / SUPPLY_NOMINAL_V / (float)CURRENT_LOOP_HZ;
    uint32_t raw[2] = {ADC_JDR1(ADC1_BASE), ADC_JDR2(ADC1_BASE)};
    float lim = g_drive.duty_limit;
    for (size_t k = 0; k < 2u; k++) {
        float i = current_a(raw[k], g_drive.duty[k]);
        g_drive.sum_ma[k] += 1000.0f * i;
        g_drive.sum_duty[k] += g_drive.duty[k];
        float duty;
        if (g_drive.current) {
            float e = (float)g_drive.setpoint[k] * (float)PROTO_CURRENT_UNIT_A - i;
            float integral = g_drive.integral[k] + ki_ts * e;
            duty = kp * e + integral;
            if (duty > lim || duty < -lim) {
                duty = clampf(duty, lim);
            } else {
                g_drive.integral[k] = clampf(integral, lim);
            }
        } else {
            duty = (float)g_drive.setpoint[k] / (float)PROTO_DUTY_MAX;
        }
        g_drive.duty[k] = duty;
    }
    g_drive.samples++;
    bridge_set(AZ_INA_PORT, AZ_INA_PIN, AZ_INB_PORT, AZ_INB_PIN, &TIM_CCR1(TIM1_BASE),
               g_drive.duty[0]);
    bridge_set(EL_INA_PORT, EL_INA_PIN, EL_INB_PORT, EL_INB_PIN, &TIM_CCR2(TIM1_BASE),
               g_drive.duty[1]);
}

/* ------------------------------------------------------------------------------------------ */
/* Encoders: TIM3 and TIM4 in encoder mode 3 (x4), 16-bit counters extended to 32 bits. */

static void encoder_timer_init(uint32_t tim)
{
    TIM_CR1(tim) = 0u;
    TIM_SMCR(tim) = TIM_SMCR_SMS_ENCODER3;
    TIM_CCMR1(tim) = TIM_CCMR1_CC1S_TI1 | (ENC_FILTER << TIM_CCMR1_IC1F_POS) |
                     TIM_CCMR1_CC2S_TI2 | (ENC_FILTER << TIM_CCMR1_IC2F_POS);
    TIM_CCER(tim) = 0u; /* both inputs non-inverted */
    TIM_PSC(tim) = 0u;
    TIM_ARR(tim) = 0xFFFFu;
    TIM_EGR(tim) = TIM_EGR_UG;
    TIM_CNT(tim) = 0u;
    TIM_CR1(tim) = TIM_CR1_CEN;
}

static void encoders_init(void)
{
    RCC_APB1ENR |= RCC_APB1ENR_TIM3 | RCC_APB1ENR_TIM4;
    (void)RCC_APB1ENR;
    gpio_config(AZ_ENC_A_PORT, AZ_ENC_A_PIN, GPIO_MODE_AF, GPIO_PULL_UP, ENC_AF);
    gpio_config(AZ_ENC_B_PORT, AZ_ENC_B_PIN, GPIO_MODE_AF, GPIO_PULL_UP, ENC_AF);
    gpio_config(EL_ENC_A_PORT, EL_ENC_A_PIN, GPIO_MODE_AF, GPIO_PULL_UP, ENC_AF);
    gpio_config(EL_ENC_B_PORT, EL_ENC_B_PIN, GPIO_MODE_AF, GPIO_PULL_UP, ENC_AF);
    encoder_timer_init(TIM3_BASE);
    encoder_timer_init(TIM4_BASE);
}

static int32_t wrap16(uint16_t delta)
{
    return (delta & 0x8000u) ? (int32_t)delta - 65536 : (int32_t)delta;
}

/* Called once per period: the counters cannot move by 32768 counts in a period (the joint
 * turns at most 2 rad/s, 460 counts/s). Counts restart at 0 on reset (status RESET). */
static void encoders_latch(int32_t counts[2])
{
    uint16_t c[2] = {(uint16_t)TIM_CNT(TIM3_BASE), (uint16_t)TIM_CNT(TIM4_BASE)};
    for (size_t k = 0; k < 2u; k++) {
        g_enc_count[k] += wrap16((uint16_t)(c[k] - g_enc_last[k]));
        g_enc_last[k] = c[k];
        counts[k] = g_enc_count[k];
    }
}

/* ------------------------------------------------------------------------------------------ */
/* ADC1: the two CS channels as an injected pair triggered by TIM1 (JDR1, JDR2, interrupt);
 * the bus divider as the regular channel, converted continuously into g_vbus_raw by DMA2
 * stream 0 (channel 0), interrupted by the injected pair. */

static void adc_init(void)
{
    RCC_APB2ENR |= RCC_APB2ENR_ADC1;
    RCC_AHB1ENR |= RCC_AHB1ENR_DMA2;
    (void)RCC_AHB1ENR;
    gpio_config(AZ_CS_PORT, AZ_CS_PIN, GPIO_MODE_ANALOG, GPIO_PULL_NONE, 0u);
    gpio_config(EL_CS_PORT, EL_CS_PIN, GPIO_MODE_ANALOG, GPIO_PULL_NONE, 0u);
    gpio_config(VBUS_PORT, VBUS_PIN, GPIO_MODE_ANALOG, GPIO_PULL_NONE, 0u);

    DMA_SCR(DMA2_BASE, 0u) = 0u;
    for (uint32_t n = 0; n < 1000u && (DMA_SCR(DMA2_BASE, 0u) & DMA_SCR_EN) != 0u; n++) {
    }
    DMA_SPAR(DMA2_BASE, 0u) = (uint32_t)(uintptr_t)&ADC_DR(ADC1_BASE);
    DMA_SM0AR(DMA2_BASE, 0u) = (uint32_t)(uintptr_t)&g_vbus_raw;
    DMA_SNDTR(DMA2_BASE, 0u) = 1u;
    DMA_SCR(DMA2_BASE, 0u) = (0u << DMA_SCR_CHSEL_POS) | DMA_SCR_MSIZE_16 | DMA_SCR_PSIZE_16 |
                             DMA_SCR_CIRC | DMA_SCR_EN;

    ADC_CCR = ADC_CCR_ADCPRE_DIV4; /* 25 MHz at PCLK2 = 100 MHz */
    ADC_CR1(ADC1_BASE) = ADC_CR1_SCAN | ADC_CR1_JEOCIE;
    /* 28 cycles for the CS pair (1.6 us each at 25 MHz), 480 for the divider. */
    ADC_SMPR2(ADC1_BASE) = (ADC_SMP_28 << (3u * AZ_CS_CHANNEL)) |
                           (ADC_SMP_28 << (3u * EL_CS_CHANNEL)) |
                           (ADC_SMP_480 << (3u * VBUS_CHANNEL));
    ADC_SQR1(ADC1_BASE) = 0u; /* one regular conversion */
    ADC_SQR3(ADC1_BASE) = VBUS_CHANNEL;
    ADC_JSQR(ADC1_BASE) = ADC_JSQR_JL_2 | (AZ_CS_CHANNEL << ADC_JSQR_JSQ3_POS) |
                          (EL_CS_CHANNEL << ADC_JSQR_JSQ4_POS);
    ADC_CR2(ADC1_BASE) = ADC_CR2_ADON | ADC_CR2_CONT | ADC_CR2_DMA | ADC_CR2_DDS |
                         ADC_CR2_JEXTSEL_TIM1_TRGO | ADC_CR2_JEXTEN_RISING;
    ADC_CR2(ADC1_BASE) |= ADC_CR2_SWSTART;
    nvic_enable(IRQ_ADC, PRIO_CURRENT);
}

static int16_t sat_i16f(float v)
{
    if (v >= 32767.0f) {
        return INT16_MAX;
    }
    if (v <= -32768.0f) {
        return INT16_MIN;
    }
    return (int16_t)(v < 0.0f ? v - 0.5f : v + 0.5f);
}

/* The period that ended: mean current (mA) and duty (1e-4) over its PWM periods. */
static void drive_latch(int16_t current_ma[2], int16_t duty[2])
{
    uint32_t primask = irq_save();
    uint32_t n = g_drive.samples;
    for (size_t k = 0; k < 2u; k++) {
        float ma = n ? g_drive.sum_ma[k] / (float)n : 0.0f;
        float d = n ? g_drive.sum_duty[k] / (float)n : g_drive.duty[k];
        current_ma[k] = sat_i16f(ma);
        duty[k] = sat_i16f(d * (float)PROTO_DUTY_MAX);
        g_drive.sum_ma[k] = 0.0f;
        g_drive.sum_duty[k] = 0.0f;
    }
    g_drive.samples = 0u;
    irq_restore(primask);
}

static uint16_t supply_mv(uint16_t raw)
{
    float mv = (float)raw * (ADC_VREF_MV / ADC_FULL_SCALE) *
               ((VBUS_R_TOP_OHM + VBUS_R_BOTTOM_OHM) / VBUS_R_BOTTOM_OHM);
    return mv >= 65535.0f ? (uint16_t)65535u : (uint16_t)(mv + 0.5f);
}

/* ------------------------------------------------------------------------------------------ */
/* USART2 at 921600 baud, 8N1; transmit through a ring drained by the TXE interrupt. */

#define TX_RING_LEN 1024u /* 11 periods of TELEMETRY */
static uint8_t g_tx_ring[TX_RING_LEN];
static volatile uint32_t g_tx_head; /* written by the period context (and boot) */
static volatile uint32_t g_tx_tail; /* written by the UART interrupt */

static void uart_init(void)
{
    RCC_APB1ENR |= RCC_APB1ENR_USART2;
    (void)RCC_APB1ENR;
    gpio_config(UART_TX_PORT, UART_TX_PIN, GPIO_MODE_AF, GPIO_PULL_NONE, UART_AF);
    gpio_config(UART_RX_PORT, UART_RX_PIN, GPIO_MODE_AF, GPIO_PULL_UP, UART_AF);
    USART_CR1(USART2_BASE) = 0u;
    /* Oversampling by 16: BRR = f_PCLK1 / baud (54 at 50 MHz: 925926 baud, +0.47 %). */
    USART_BRR(USART2_BASE) = (g_clock.pclk1_hz + UART_BAUD / 2u) / UART_BAUD;
    USART_CR2(USART2_BASE) = 0u;
    USART_CR3(USART2_BASE) = 0u;
    USART_CR1(USART2_BASE) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
    nvic_enable(IRQ_USART2, PRIO_UART);
}

static bool uart_tx(void *ctx, const uint8_t *data, size_t len)
{
    (void)ctx;
    uint32_t primask = irq_save();
    uint32_t head = g_tx_head;
    uint32_t used = head - g_tx_tail;
    if (len > TX_RING_LEN - used) {
        irq_restore(primask);
        return false;
    }
    for (size_t i = 0; i < len; i++) {
        g_tx_ring[(head + (uint32_t)i) % TX_RING_LEN] = data[i];
    }
    g_tx_head = head + (uint32_t)len;
    USART_CR1(USART2_BASE) |= USART_CR1_TXEIE;
    irq_restore(primask);
    return true;
}

void USART2_IRQHandler(void)
{
    uint32_t sr = USART_SR(USART2_BASE);
    if ((sr & (USART_SR_RXNE | USART_SR_ORE)) != 0u) {
        /* Reading SR then DR clears RXNE and ORE; a lost byte spoils its frame, which the
         * decoder then drops and counts (rx_bad). */
        uint8_t byte = (uint8_t)USART_DR(USART2_BASE);
        if ((sr & USART_SR_ORE) != 0u) {
            g_diag.uart_overruns++;
        }
        app_rx_byte(&g_app, byte, TIM_CNT(TIM5_BASE));
    }
    if ((USART_CR1(USART2_BASE) & USART_CR1_TXEIE) != 0u && (sr & USART_SR_TXE) != 0u) {
        uint32_t tail = g_tx_tail;
        if (tail != g_tx_head) {
            USART_DR(USART2_BASE) = g_tx_ring[tail % TX_RING_LEN];
            g_tx_tail = tail + 1u;
        } else {
            USART_CR1(USART2_BASE) &= ~USART_CR1_TXEIE;
        }
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Board clock and control period: TIM5, 32 bits at 1 MHz, so t_us = CNT wraps exactly as
 * the protocol's u32 microseconds; channel 1 compares at each period start. */

static void set_period(void *ctx, uint16_t period_us)
{
    (void)ctx;
    g_period_us = period_us; /* used for the next compare scheduled (the following period) */
}

static void timebase_init(void)
{
    RCC_APB1ENR |= RCC_APB1ENR_TIM5;
    (void)RCC_APB1ENR;
    DBGMCU_APB1_FZ |= DBGMCU_APB1_FZ_IWDG_STOP | DBGMCU_APB1_FZ_TIM5_STOP;
    TIM_CR1(TIM5_BASE) = 0u;
    TIM_PSC(TIM5_BASE) = g_clock.tim_apb1_hz / 1000000u - 1u;
    TIM_ARR(TIM5_BASE) = 0xFFFFFFFFu;
    TIM_EGR(TIM5_BASE) = TIM_EGR_UG; /* load the prescaler */
    TIM_SR(TIM5_BASE) = 0u;
    TIM_CNT(TIM5_BASE) = 0u;
    TIM_CCR1(TIM5_BASE) = g_period_us;
    TIM_DIER(TIM5_BASE) = TIM_DIER_CC1IE;
    nvic_enable(IRQ_TIM5, PRIO_PERIOD);
    TIM_CR1(TIM5_BASE) = TIM_CR1_CEN;
}

static void iwdg_init(void)
{
    g_diag.iwdg_reset = (RCC_CSR >> 29) & 1u; /* IWDGRSTF */
    RCC_CSR |= RCC_CSR_RMVF;                  /* clear the reset flags for the next reset */
    IWDG_KR = IWDG_KEY_START; /* also starts the LSI */
    IWDG_KR = IWDG_KEY_UNLOCK;
    IWDG_PR = IWDG_PRESCALER_DIV4;
    IWDG_RLR = IWDG_RELOAD;
    for (uint32_t n = 0; n < 100000u && IWDG_SR != 0u; n++) {
    }
    IWDG_KR = IWDG_KEY_REFRESH;
}

static void led_update(uint32_t t_us, uint16_t status)
{
    /* On while enabled; otherwise 1 Hz, or 5 Hz with a latched fault or on the HSI. */
    bool fast = (status & (PROTO_ST_FAULTS | APP_ST_CLOCK_FALLBACK)) != 0u;
    bool on;
    if ((status & PROTO_ST_ENABLED) != 0u) {
        on = true;
    } else {
        on = ((t_us / (fast ? 100000u : 500000u)) & 1u) != 0u;
    }
    gpio_write(LED_PORT, LED_PIN, on);
}

static void period_start(uint32_t t_us)
{
    app_sample_t s;
    encoders_latch(s.counts);
    drive_latch(s.current_ma, s.duty);
    s.supply_measured = VBUS_SENSE != 0;
    s.supply_mv = VBUS_SENSE != 0 ? supply_mv(g_vbus_raw) : 0u;
    bool low[2] = {!gpio_read(AZ_DIAG_PORT, AZ_DIAG_PIN), !gpio_read(EL_DIAG_PORT, EL_DIAG_PIN)};
    s.driver_fault = false;
    for (size_t k = 0; k < 2u; k++) {
        g_diag_low[k] = low[k] ? (uint8_t)(g_diag_low[k] < 255u ? g_diag_low[k] + 1u : 255u)
                               : 0u;
        if (g_diag_low[k] >= DIAG_LOW_PERIODS) {
            s.driver_fault = true;
        }
    }
    app_period(&g_app, t_us, &s, NULL);
    IWDG_KR = IWDG_KEY_REFRESH;
    led_update(t_us, (uint16_t)(g_app.wd.status | g_app.extra_status));
}

void TIM5_IRQHandler(void)
{
    if ((TIM_SR(TIM5_BASE) & TIM_SR_CC1IF) == 0u) {
        TIM_SR(TIM5_BASE) = 0u;
        return;
    }
    TIM_SR(TIM5_BASE) = ~TIM_SR_CC1IF;
    uint32_t t = TIM_CCR1(TIM5_BASE);
    uint32_t next = t + g_period_us;
    /* If a period ran past the next start, skip to the first start still ahead (a compare
     * in the past would come back only after the 32-bit counter wraps, 71.6 min later). */
    while ((int32_t)(TIM_CNT(TIM5_BASE) - next) >= 0) {
        next += g_period_us;
        g_diag.late_periods++;
    }
    TIM_CCR1(TIM5_BASE) = next;
    period_start(t);
}

/* ------------------------------------------------------------------------------------------ */

int main(void)
{
    gpio_init();
    clock_init_100mhz(&g_clock);
    g_diag.clock_timeouts = g_clock.timeouts;
    pwm_init();
    encoders_init();
    adc_init();

    const app_io_t io = {
        .ctx = NULL,
        .tx = uart_tx,
        .apply_duty = apply_duty,
        .set_period = set_period,
        .sim_reset = NULL,
    };
    app_init(&g_app, PROTO_VARIANT_HARDWARE, &io);
    if (!g_clock.pll) {
        g_app.extra_status |= APP_ST_CLOCK_FALLBACK;
    }
    g_period_us = app_config(&g_app)->period_us;
    uart_init();
    app_boot(&g_app);
    iwdg_init();
    timebase_init();
    for (;;) {
        wait_for_interrupt();
    }
}

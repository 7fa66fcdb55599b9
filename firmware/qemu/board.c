/*
 * QEMU build (qemu-system-arm -M netduinoplus2, an STM32F405): the hardware build's
 * application, protocol and watchdog with the encoders, PWM, current loop and ADC replaced
 * by the plant model (src/plant_model.c with the constants of src/sim_params.h): duties drive
 * the voltage-mode actuator, currents (COMMAND with CURRENT) an ideal current loop within the
 * supply voltage, as solartrack_sim.link.board does. INFO variant 1, status SIMULATED; SIM_TRUTH
 * after every TELEMETRY; SIM_RESET accepted while disabled.
 *
 * What QEMU 7.2 models and what it does not (checked on this machine):
 * - USART1 at 0x40011000 is the first serial port; transmission is synchronous (TXE always
 *   set, no TXE interrupt), reception raises the RXNE interrupt one byte at a time;
 * - SysTick counts the 168 MHz system clock "at about real time": it is the control period;
 * - RCC is not modelled (reads 0): clock_init_100mhz runs exactly as on the Nucleo, times out
 *   on the PLL and falls back; its result is recorded and does not set the hardware build's
 *   CLOCK_FALLBACK status bit, which would be true of every QEMU run.
 *
 * Priorities: SysTick 0, USART1 1. Unlike a real UART, QEMU's holds the next byte until the
 * last one is read, so reception can wait behind the period without loss, and the period
 * never sees the board clock half-updated. QEMU writes every transmitted byte synchronously
 * under its global lock, which starves its delivery of received bytes while the period's
 * 72 bytes go out; uart_tx therefore takes a waiting received byte after each byte it sends
 * (measured on two loaded cores: 300 received bytes/s without, several kB/s with).
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "app.h"
#include "clock.h"
#include "plant_model.h"
#include "protocol.h"
#include "sim_params.h"
#include "stm32f4_regs.h"

#ifndef SIM_LOCKSTEP
#define SIM_LOCKSTEP 0 /* 1: the lockstep image (make qemu-lockstep) */
#endif

#define QEMU_SYSCLK_HZ 168000000u /* hw/arm/netduinoplus2.c, SYSCLK_FRQ */
#define CYCLES_PER_US (QEMU_SYSCLK_HZ / 1000000u)
#define SIM_SUPPLY_MV 12000u
#define PRIO_PERIOD 0u
#define PRIO_UART 1u

typedef struct {
    uint32_t clock_timeouts;
    uint32_t plant_errors;
    uint32_t tx_stalls;
} board_diag_t;

volatile board_diag_t g_diag;
static app_t g_app;
static sim_model_t g_model;
static clock_info_t g_clock;
/* Board clock: the time of the last period start and the lengths of the running interval
 * and of the one SysTick's reload register holds for the next wrap. */
static volatile uint32_t g_t_base;
static volatile uint32_t g_len_running = 1000u;
static volatile uint32_t g_len_next = 1000u;

static uint32_t now_us(void);

/* One received byte, if there is one (also called between transmitted bytes, see uart_tx).
 * Interrupts are masked: the decoder must not be entered twice (the lockstep image sends from
 * thread mode, where the USART interrupt can preempt). */
static void uart_poll_rx(void)
{
    uint32_t primask = irq_save();
    if ((USART_SR(USART1_BASE) & USART_SR_RXNE) != 0u) {
        uint8_t byte = (uint8_t)USART_DR(USART1_BASE);
        app_rx_byte(&g_app, byte, now_us());
    }
    irq_restore(primask);
}

static bool uart_tx(void *ctx, const uint8_t *data, size_t len)
{
    (void)ctx;
    for (size_t i = 0; i < len; i++) {
        uint32_t n = 0;
        while ((USART_SR(USART1_BASE) & USART_SR_TXE) == 0u) {
            if (++n > 100000u) {
                g_diag.tx_stalls++;
                return false;
            }
        }
        USART_DR(USART1_BASE) = data[i];
        /* QEMU writes each byte synchronously under its global lock; a byte waiting in the
         * receive register is taken here, so that reception is not starved while the
         * period's 72 bytes go out (measured: without this, 300 received bytes/s). */
        uart_poll_rx();
    }
    return true;
}

#if SIM_LOCKSTEP
/* Lockstep: the board's clock stands at the period start while the board waits for the
 * host; SysTick only counts wall milliseconds for the wait's time-out. */
static volatile uint32_t g_wall_ms;

static uint32_t now_us(void)
{
    return g_t_base;
}
#else
static uint32_t now_us(void)
{
    uint32_t primask = irq_save();
    uint32_t base = g_t_base;
    uint32_t running = g_len_running;
    uint32_t load = SYST_RVR;
    uint32_t val = SYST_CVR;
    bool wrapped = (SCB_ICSR & SCB_ICSR_PENDSTSET) != 0u;
    irq_restore(primask);
    uint32_t elapsed = wrapped ? running : (load - val) / CYCLES_PER_US;
    return base + (elapsed > running ? running : elapsed);
}
#endif

void USART1_IRQHandler(void)
{
    /* The period (SysTick, higher priority) also takes bytes, in uart_tx: uart_poll_rx masks
     * interrupts, so the period waits for this byte (a microsecond at most). */
    uart_poll_rx();
}

static void apply_duty(void *ctx, const int16_t setpoint[2], bool current)
{
    (void)ctx;
    sim_model_apply(&g_model, setpoint, current);
}

static void set_period(void *ctx, uint16_t period_us)
{
    (void)ctx;
    /* Takes effect at the next wrap: the interval already running keeps its length. */
#if !SIM_LOCKSTEP
    SYST_RVR = (uint32_t)period_us * CYCLES_PER_US - 1u;
#endif
    g_len_next = period_us;
}

static bool sim_reset(void *ctx, const float q[2])
{
    (void)ctx;
    return sim_model_reset(&g_model, (double)q[0], (double)q[1]);
}

#if SIM_LOCKSTEP
void SysTick_Handler(void)
{
    g_wall_ms++;
}

static void sample(app_sample_t *s)
{
    sim_model_sample(&g_model, s->counts, s->current_ma, s->duty);
    s->supply_mv = SIM_SUPPLY_MV;
    s->supply_measured = true;
    s->driver_fault = false;
}

/*
 * The virtual board's --clock lockstep (solartrack_sim/link/virtual_board.py): TELEMETRY, wait for
 * the COMMAND that answers it (up to LOCKSTEP_TIMEOUT_MS of wall time once commands flow: a
 * host that stalls longer is treated as gone, and the watchdog trips 5 ms of board time on;
 * before the first one as long as it takes, repeating the TELEMETRY every
 * LOCKSTEP_REPEAT_MS for a reader that opened the pty late), apply it over this period,
 * SIM_TRUTH, integrate the period. Deterministic and as fast as QEMU and the loop go.
 */
#define LOCKSTEP_TIMEOUT_MS 1000u
#define LOCKSTEP_REPEAT_MS 500u

__attribute__((noreturn)) static void run_lockstep(void)
{
    bool commanded = false;
    for (;;) {
        uint32_t t = g_t_base;
        app_sample_t s;
        sample(&s);
        app_lockstep_sample(&g_app, t, &s);
        uint32_t since = g_wall_ms;
        uint32_t repeat = since + LOCKSTEP_REPEAT_MS;
        for (;;) {
            if (app_lockstep_receive(&g_app)) {
                commanded = true;
                break;
            }
            uint32_t now = g_wall_ms;
            if (commanded && now - since > LOCKSTEP_TIMEOUT_MS) {
                break;
            }
            if (!commanded && (int32_t)(now - repeat) >= 0) {
                repeat = now + LOCKSTEP_REPEAT_MS;
                sample(&s); /* a SIM_RESET may have moved the mount */
                app_lockstep_sample(&g_app, t, &s);
            }
            wait_for_interrupt();
        }
        /* The truth of this period: the state at its start (after any SIM_RESET). */
        proto_sim_truth_t truth;
        truth.t_us = t;
        truth.q[0] = (float)g_model.x[0];
        truth.q[1] = (float)g_model.x[1];
        truth.qd[0] = (float)g_model.x[2];
        truth.qd[1] = (float)g_model.x[3];
        app_lockstep_apply(&g_app, NULL); /* applies the duties through apply_duty */
        truth.tau[0] = (float)g_model.tau_applied[0];
        truth.tau[1] = (float)g_model.tau_applied[1];
        app_send_sim_truth(&g_app, &truth);
        if (sim_model_advance(&g_model, (double)g_len_running * 1.0e-6) != SIM_STATUS_OK) {
            g_diag.plant_errors++;
        }
        g_t_base = t + g_len_running;
        g_len_running = g_len_next;
    }
}
#else
void SysTick_Handler(void)
{
    uint32_t t = g_t_base + g_len_running;
    g_t_base = t;
    g_len_running = g_len_next;

    /* The sample at the period start: counts and currents of the true state at t. */
    app_sample_t s;
    sim_model_sample(&g_model, s.counts, s.current_ma, s.duty);
    s.supply_mv = SIM_SUPPLY_MV;
    s.supply_measured = true;
    s.driver_fault = false;
    proto_sim_truth_t truth;
    truth.t_us = t;
    truth.q[0] = (float)g_model.x[0];
    truth.q[1] = (float)g_model.x[1];
    truth.qd[0] = (float)g_model.x[2];
    truth.qd[1] = (float)g_model.x[3];

    app_period(&g_app, t, &s, NULL); /* applies the duties through apply_duty */

    truth.tau[0] = (float)g_model.tau_applied[0];
    truth.tau[1] = (float)g_model.tau_applied[1];
    app_send_sim_truth(&g_app, &truth);
    if (sim_model_advance(&g_model, (double)g_len_running * 1.0e-6) != SIM_STATUS_OK) {
        g_diag.plant_errors++;
    }
}
#endif

int main(void)
{
    clock_init_100mhz(&g_clock);
    g_diag.clock_timeouts = g_clock.timeouts;
    RCC_APB2ENR |= RCC_APB2ENR_USART1;

    sim_model_init(&g_model, SIM_PLANT_P, SIM_ACT_P, SIM_PLANT_CURRENT_P, SIM_ACT_CURRENT_P,
                   SIM_ENC_P);
    (void)sim_model_reset(&g_model, 0.0, 0.0);

    const app_io_t io = {
        .ctx = NULL,
        .tx = uart_tx,
        .apply_duty = apply_duty,
        .set_period = set_period,
        .sim_reset = sim_reset,
    };
    app_init(&g_app, PROTO_VARIANT_QEMU, &io);
    uint32_t period = app_config(&g_app)->period_us;
    g_len_running = period;
    g_len_next = period;

    USART_CR1(USART1_BASE) = 0u;
    USART_BRR(USART1_BASE) = (g_clock.pclk2_hz + 921600u / 2u) / 921600u;
    USART_CR1(USART1_BASE) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
    app_boot(&g_app);

    SYST_CSR = 0u;
#if SIM_LOCKSTEP
    SYST_RVR = 1000u * CYCLES_PER_US - 1u; /* a wall millisecond, for the wait's time-out */
#else
    SYST_RVR = period * CYCLES_PER_US - 1u;
#endif
    SYST_CVR = 0u;
    SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu) | ((uint32_t)(PRIO_PERIOD << 4) << 24);
    nvic_enable(IRQ_USART1, PRIO_UART);
    SYST_CSR = SYST_CSR_CLKSOURCE | SYST_CSR_TICKINT | SYST_CSR_ENABLE;
#if SIM_LOCKSTEP
    run_lockstep();
#else
    for (;;) {
        wait_for_interrupt();
    }
#endif
}

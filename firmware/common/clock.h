/*
 * System clock of the STM32F411: 100 MHz from the 16 MHz HSI through the PLL, every ready
 * flag waited for with a time-out; if the PLL (or the switch to it) never comes, the MCU
 * stays on the HSI at 16 MHz and the result says so.
 */
#ifndef SOLARTRACK_CLOCK_H
#define SOLARTRACK_CLOCK_H

#include <stdbool.h>
#include <stdint.h>

typedef struct {
    uint32_t sysclk_hz;
    uint32_t pclk1_hz;     /* APB1: USART2, TIM3/4/5 */
    uint32_t pclk2_hz;     /* APB2: TIM1, ADC1 */
    uint32_t tim_apb1_hz;  /* timer clock of APB1 (2 x PCLK1 when APB1 is divided) */
    uint32_t tim_apb2_hz;
    bool pll;              /* running from the PLL at 100 MHz */
    uint8_t timeouts;      /* bit 0 HSIRDY, 1 PLLRDY, 2 VOSRDY, 3 SWS */
} clock_info_t;

#define CLOCK_TIMEOUT_HSI 0x01u
#define CLOCK_TIMEOUT_PLL 0x02u
#define CLOCK_TIMEOUT_VOS 0x04u
#define CLOCK_TIMEOUT_SWS 0x08u

/* Polls of a ready flag before giving up: at 16 MHz about 20 ms, far above the PLL's
 * typical lock time (about 100 us) and short enough not to delay the boot noticeably. */
#define CLOCK_READY_POLLS 40000u

void clock_init_100mhz(clock_info_t *info);

#endif /* SOLARTRACK_CLOCK_H */

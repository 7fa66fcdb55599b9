/*
 * Pin map and analog scaling of the hardware build: a Nucleo-F411RE and two Pololu VNH5019
 * carriers (firmware/README.md has the wiring table). Every pin below is used once; the
 * ST-LINK's virtual COM port (USART2 on PA2/PA3), SWD (PA13/PA14) and SWO (PB3) are left
 * alone.
 *
 * Timers: TIM5 (32-bit) is the board clock, 1 MHz free running, its channel 1 compare the
 * control period; TIM1 makes the 20 kHz PWM of both bridges; TIM3 and TIM4 (16-bit) count
 * the encoders x4, extended to 32 bits in software every period. TIM2 (the other 32-bit
 * timer) is free.
 */
#ifndef SOLARTRACK_BOARD_CONFIG_H
#define SOLARTRACK_BOARD_CONFIG_H

#include "stm32f4_regs.h"

/* Bridges: PWM on TIM1 CH1/CH2 (AF1), centre-aligned so that every on-time is centred on the
 * counter's bottom, where TIM1 CH4 (internal, no pin) triggers the ADC's injected current
 * samples; direction INA/INB, EN/DIAG as inputs. */
#define PWM_HZ 20000u
#define AZ_PWM_PORT GPIOA_BASE /* PA8, Arduino D7, TIM1_CH1 */
#define AZ_PWM_PIN 8u
#define EL_PWM_PORT GPIOA_BASE /* PA9, Arduino D8, TIM1_CH2 */
#define EL_PWM_PIN 9u
#define PWM_AF 1u
#define AZ_INA_PORT GPIOA_BASE /* PA10, Arduino D2 */
#define AZ_INA_PIN 10u
#define AZ_INB_PORT GPIOB_BASE /* PB5, Arduino D4 */
#define AZ_INB_PIN 5u
#define EL_INA_PORT GPIOB_BASE /* PB4, Arduino D5 */
#define EL_INA_PIN 4u
#define EL_INB_PORT GPIOB_BASE /* PB10, Arduino D6 */
#define EL_INB_PIN 10u
#define AZ_DIAG_PORT GPIOC_BASE /* PC7, Arduino D9: ENA/DIAGA and ENB/DIAGB of the carrier */
#define AZ_DIAG_PIN 7u
#define EL_DIAG_PORT GPIOB_BASE /* PB8, Arduino D15 */
#define EL_DIAG_PIN 8u
/* Periods a DIAG line must read low in a row before DRIVER_FAULT latches (a single glitch
 * on a long wire does not stop the tracker; a real fault holds the line low). */
#define DIAG_LOW_PERIODS 2u

/* Encoders: TIM3 CH1/CH2 and TIM4 CH1/CH2 (AF2), 5 V tolerant inputs with pull-ups. */
#define AZ_ENC_A_PORT GPIOA_BASE /* PA6, Arduino D12 */
#define AZ_ENC_A_PIN 6u
#define AZ_ENC_B_PORT GPIOA_BASE /* PA7, Arduino D11 */
#define AZ_ENC_B_PIN 7u
#define EL_ENC_A_PORT GPIOB_BASE /* PB6, Arduino D10 */
#define EL_ENC_A_PIN 6u
#define EL_ENC_B_PORT GPIOB_BASE /* PB7, morpho CN7 pin 21 */
#define EL_ENC_B_PIN 7u
#define ENC_AF 2u
#define ENC_FILTER 0x3u /* IC1F/IC2F: f_CK_INT, N = 8 (80 ns at 100 MHz) */

/* ADC1: the carriers' CS outputs and the bus divider. */
#define AZ_CS_PORT GPIOA_BASE /* PA0, Arduino A0, ADC1_IN0 */
#define AZ_CS_PIN 0u
#define AZ_CS_CHANNEL 0u
#define EL_CS_PORT GPIOA_BASE /* PA1, Arduino A1, ADC1_IN1 */
#define EL_CS_PIN 1u
#define EL_CS_CHANNEL 1u
#define VBUS_PORT GPIOA_BASE /* PA4, Arduino A2, ADC1_IN4 */
#define VBUS_PIN 4u
#define VBUS_CHANNEL 4u
#define ADC_VREF_MV 3300.0f
#define ADC_FULL_SCALE 4095.0f
/* VNH5019 carrier CS: about 140 mV per ampere (Pololu's figure for its 1.5 kOhm load). */
#define CS_MV_PER_A 140.0f
/* Bus divider: 47 kOhm over 10 kOhm, 18.8 V full scale. 0 disables the measurement
 * (TELEMETRY.supply_mv = 0 and SUPPLY_LOW never set). */
#ifndef VBUS_SENSE
#define VBUS_SENSE 1
#endif
#define VBUS_R_TOP_OHM 47000.0f
#define VBUS_R_BOTTOM_OHM 10000.0f

/* USART2 to the ST-LINK virtual COM port: PA2 TX, PA3 RX (AF7). */
#define UART_BAUD 921600u
#define UART_TX_PORT GPIOA_BASE
#define UART_TX_PIN 2u
#define UART_RX_PORT GPIOA_BASE
#define UART_RX_PIN 3u
#define UART_AF 7u

/* User LED LD2 on PA5 (Arduino D13). */
#define LED_PORT GPIOA_BASE
#define LED_PIN 5u

/* Current loop (COMMAND with CURRENT): a PI on the sensed current at the PWM rate, with its
 * zero on the motor's electrical pole, R / L, and a 500 Hz crossover; gains in duty
 * (fraction) per ampere at the nominal 12 V. The armature inductance is not published (the
 * simulation assumes 1-3 mH, docs/sim.md): 2 mH here; measure it at the first power-up. */
#define CURRENT_LOOP_HZ PWM_HZ
#define MOTOR_R_OHM 8.33f
#define MOTOR_L_H 2.0e-3f
#define CURRENT_CROSSOVER_HZ 500.0f
#define SUPPLY_NOMINAL_V 12.0f

/* Interrupt priorities (0 highest): the UART must never wait behind other work (one byte
 * every 10.9 us at 921600 baud, a single receive register); the current loop runs at the
 * PWM rate, in a microsecond; the period's work, the longest, comes last. */
#define PRIO_UART 0u
#define PRIO_CURRENT 1u
#define PRIO_PERIOD 2u

/* Independent watchdog: LSI (~32 kHz) / 4, reload 400: about 50 ms without a period. */
#define IWDG_PRESCALER_DIV4 0u
#define IWDG_RELOAD 400u

#endif /* SOLARTRACK_BOARD_CONFIG_H */

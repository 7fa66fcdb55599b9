/*
 * The few STM32F4 and Cortex-M4 registers the firmware uses, from the reference manuals
 * (RM0383 for the STM32F411, RM0090 for the STM32F405 that QEMU's netduinoplus2 models) and
 * the ARMv7-M architecture manual. Written by hand: no vendor headers (CMSIS is not
 * available offline) and no code generator. Addresses and bit positions are the same on
 * both parts for everything listed here.
 */
#ifndef SOLARTRACK_STM32F4_REGS_H
#define SOLARTRACK_STM32F4_REGS_H

#include <stdint.h>

#define REG32(addr) (*(volatile uint32_t *)(uintptr_t)(addr))
#define REG8(addr) (*(volatile uint8_t *)(uintptr_t)(addr))

/* ---- Cortex-M4 system control ---- */
#define SCB_ICSR REG32(0xE000ED04u)
#define SCB_VTOR REG32(0xE000ED08u)
#define SCB_AIRCR REG32(0xE000ED0Cu)
#define SCB_SHPR3 REG32(0xE000ED20u)
#define SCB_CFSR REG32(0xE000ED28u)
#define SCB_HFSR REG32(0xE000ED2Cu)
#define SCB_CPACR REG32(0xE000ED88u)
#define SCB_ICSR_PENDSTSET (1u << 26)

#define SYST_CSR REG32(0xE000E010u)
#define SYST_RVR REG32(0xE000E014u)
#define SYST_CVR REG32(0xE000E018u)
#define SYST_CSR_ENABLE (1u << 0)
#define SYST_CSR_TICKINT (1u << 1)
#define SYST_CSR_CLKSOURCE (1u << 2) /* the processor clock */

#define NVIC_ISER(n) REG32(0xE000E100u + 4u * (n))
#define NVIC_ICER(n) REG32(0xE000E180u + 4u * (n))
#define NVIC_IPR(irq) REG8(0xE000E400u + (irq))

#define DBGMCU_APB1_FZ REG32(0xE0042008u)
#define DBGMCU_APB1_FZ_IWDG_STOP (1u << 12)
#define DBGMCU_APB1_FZ_TIM5_STOP (1u << 3)

/* ---- Interrupt numbers (position in the vector table after the 16 system entries) ---- */
#define IRQ_ADC 18u
#define IRQ_TIM1_CC 27u
#define IRQ_TIM3 29u
#define IRQ_TIM4 30u
#define IRQ_USART1 37u
#define IRQ_USART2 38u
#define IRQ_TIM5 50u
#define IRQ_DMA2_STREAM0 56u

/* ---- RCC, PWR, FLASH interface ---- */
#define RCC_BASE 0x40023800u
#define RCC_CR REG32(RCC_BASE + 0x00u)
#define RCC_PLLCFGR REG32(RCC_BASE + 0x04u)
#define RCC_CFGR REG32(RCC_BASE + 0x08u)
#define RCC_AHB1ENR REG32(RCC_BASE + 0x30u)
#define RCC_APB1ENR REG32(RCC_BASE + 0x40u)
#define RCC_APB2ENR REG32(RCC_BASE + 0x44u)
#define RCC_CSR REG32(RCC_BASE + 0x74u)

#define RCC_CR_HSION (1u << 0)
#define RCC_CR_HSIRDY (1u << 1)
#define RCC_CR_PLLON (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)
#define RCC_PLLCFGR_PLLM_POS 0u
#define RCC_PLLCFGR_PLLN_POS 6u
#define RCC_PLLCFGR_PLLP_POS 16u
#define RCC_PLLCFGR_PLLSRC_HSE (1u << 22)
#define RCC_PLLCFGR_PLLQ_POS 24u
#define RCC_PLLCFGR_FIELDS 0x0F437FFFu /* PLLQ, PLLSRC, PLLP, PLLN, PLLM */
#define RCC_CFGR_SW_MASK 0x3u
#define RCC_CFGR_SW_HSI 0x0u
#define RCC_CFGR_SW_PLL 0x2u
#define RCC_CFGR_SWS_MASK (0x3u << 2)
#define RCC_CFGR_SWS_PLL (0x2u << 2)
#define RCC_CFGR_HPRE_MASK (0xFu << 4)
#define RCC_CFGR_PPRE1_MASK (0x7u << 10)
#define RCC_CFGR_PPRE1_DIV2 (0x4u << 10)
#define RCC_CFGR_PPRE2_MASK (0x7u << 13)
#define RCC_CSR_LSION (1u << 0)
#define RCC_CSR_RMVF (1u << 24)

#define RCC_AHB1ENR_GPIOA (1u << 0)
#define RCC_AHB1ENR_GPIOB (1u << 1)
#define RCC_AHB1ENR_GPIOC (1u << 2)
#define RCC_AHB1ENR_DMA2 (1u << 22)
#define RCC_APB1ENR_TIM3 (1u << 1)
#define RCC_APB1ENR_TIM4 (1u << 2)
#define RCC_APB1ENR_TIM5 (1u << 3)
#define RCC_APB1ENR_USART2 (1u << 17)
#define RCC_APB1ENR_PWR (1u << 28)
#define RCC_APB2ENR_TIM1 (1u << 0)
#define RCC_APB2ENR_USART1 (1u << 4)
#define RCC_APB2ENR_ADC1 (1u << 8)

#define PWR_BASE 0x40007000u
#define PWR_CR REG32(PWR_BASE + 0x00u)
#define PWR_CSR REG32(PWR_BASE + 0x04u)
#define PWR_CR_VOS_MASK (0x3u << 14)
#define PWR_CR_VOS_SCALE1 (0x3u << 14) /* STM32F411: up to 100 MHz */
#define PWR_CSR_VOSRDY (1u << 14)

#define FLASH_ACR REG32(0x40023C00u)
#define FLASH_ACR_LATENCY_MASK 0xFu
#define FLASH_ACR_PRFTEN (1u << 8)
#define FLASH_ACR_ICEN (1u << 9)
#define FLASH_ACR_DCEN (1u << 10)

/* ---- GPIO ---- */
#define GPIOA_BASE 0x40020000u
#define GPIOB_BASE 0x40020400u
#define GPIOC_BASE 0x40020800u
#define GPIO_MODER(b) REG32((b) + 0x00u)
#define GPIO_OTYPER(b) REG32((b) + 0x04u)
#define GPIO_OSPEEDR(b) REG32((b) + 0x08u)
#define GPIO_PUPDR(b) REG32((b) + 0x0Cu)
#define GPIO_IDR(b) REG32((b) + 0x10u)
#define GPIO_ODR(b) REG32((b) + 0x14u)
#define GPIO_BSRR(b) REG32((b) + 0x18u)
#define GPIO_AFR(b, n) REG32((b) + 0x20u + 4u * (n))
#define GPIO_MODE_INPUT 0u
#define GPIO_MODE_OUTPUT 1u
#define GPIO_MODE_AF 2u
#define GPIO_MODE_ANALOG 3u
#define GPIO_PULL_NONE 0u
#define GPIO_PULL_UP 1u
#define GPIO_PULL_DOWN 2u

/* ---- Timers (TIM1 advanced; TIM2 and TIM5 32-bit; TIM3 and TIM4 16-bit) ---- */
#define TIM1_BASE 0x40010000u
#define TIM2_BASE 0x40000000u
#define TIM3_BASE 0x40000400u
#define TIM4_BASE 0x40000800u
#define TIM5_BASE 0x40000C00u
#define TIM_CR1(b) REG32((b) + 0x00u)
#define TIM_CR2(b) REG32((b) + 0x04u)
#define TIM_SMCR(b) REG32((b) + 0x08u)
#define TIM_DIER(b) REG32((b) + 0x0Cu)
#define TIM_SR(b) REG32((b) + 0x10u)
#define TIM_EGR(b) REG32((b) + 0x14u)
#define TIM_CCMR1(b) REG32((b) + 0x18u)
#define TIM_CCMR2(b) REG32((b) + 0x1Cu)
#define TIM_CCER(b) REG32((b) + 0x20u)
#define TIM_CNT(b) REG32((b) + 0x24u)
#define TIM_PSC(b) REG32((b) + 0x28u)
#define TIM_ARR(b) REG32((b) + 0x2Cu)
#define TIM_CCR1(b) REG32((b) + 0x34u)
#define TIM_CCR2(b) REG32((b) + 0x38u)
#define TIM_CCR4(b) REG32((b) + 0x40u)
#define TIM_BDTR(b) REG32((b) + 0x44u)
#define TIM_CR1_CEN (1u << 0)
#define TIM_CR1_ARPE (1u << 7)
#define TIM_CR1_CMS_CENTER1 (0x1u << 5) /* centre-aligned, compare flags counting down */
#define TIM_CR2_MMS_OC4REF (0x7u << 4)  /* TRGO = OC4REF */
#define TIM_DIER_UIE (1u << 0)
#define TIM_DIER_CC1IE (1u << 1)
#define TIM_SR_UIF (1u << 0)
#define TIM_SR_CC1IF (1u << 1)
#define TIM_EGR_UG (1u << 0)
#define TIM_SMCR_SMS_ENCODER3 0x3u /* count on TI1 and TI2 edges: x4 */
#define TIM_CCMR1_CC1S_TI1 (0x1u << 0)
#define TIM_CCMR1_IC1F_POS 4u
#define TIM_CCMR1_OC1PE (1u << 3)
#define TIM_CCMR1_OC1M_PWM1 (0x6u << 4)
#define TIM_CCMR1_CC2S_TI2 (0x1u << 8)
#define TIM_CCMR1_IC2F_POS 12u
#define TIM_CCMR1_OC2PE (1u << 11)
#define TIM_CCMR1_OC2M_PWM1 (0x6u << 12)
#define TIM_CCMR2_OC4PE (1u << 11)
#define TIM_CCMR2_OC4M_PWM2 (0x7u << 12)
#define TIM_CCER_CC1E (1u << 0)
#define TIM_CCER_CC2E (1u << 4)
#define TIM_BDTR_MOE (1u << 15)

/* ---- USART ---- */
#define USART1_BASE 0x40011000u
#define USART2_BASE 0x40004400u
#define USART_SR(b) REG32((b) + 0x00u)
#define USART_DR(b) REG32((b) + 0x04u)
#define USART_BRR(b) REG32((b) + 0x08u)
#define USART_CR1(b) REG32((b) + 0x0Cu)
#define USART_CR2(b) REG32((b) + 0x10u)
#define USART_CR3(b) REG32((b) + 0x14u)
#define USART_SR_ORE (1u << 3)
#define USART_SR_RXNE (1u << 5)
#define USART_SR_TXE (1u << 7)
#define USART_CR1_RE (1u << 2)
#define USART_CR1_TE (1u << 3)
#define USART_CR1_RXNEIE (1u << 5)
#define USART_CR1_TXEIE (1u << 7)
#define USART_CR1_UE (1u << 13)

/* ---- ADC1 and DMA2 ---- */
#define ADC1_BASE 0x40012000u
#define ADC_SR(b) REG32((b) + 0x00u)
#define ADC_CR1(b) REG32((b) + 0x04u)
#define ADC_CR2(b) REG32((b) + 0x08u)
#define ADC_SMPR2(b) REG32((b) + 0x10u)
#define ADC_SQR1(b) REG32((b) + 0x2Cu)
#define ADC_SQR3(b) REG32((b) + 0x34u)
#define ADC_JSQR(b) REG32((b) + 0x38u)
#define ADC_JDR1(b) REG32((b) + 0x3Cu)
#define ADC_JDR2(b) REG32((b) + 0x40u)
#define ADC_DR(b) REG32((b) + 0x4Cu)
#define ADC_SR_JEOC (1u << 2)
#define ADC_CR1_JEOCIE (1u << 7)
#define ADC_CR2_JEXTSEL_TIM1_TRGO (0x1u << 16)
#define ADC_CR2_JEXTEN_RISING (0x1u << 20)
#define ADC_JSQR_JL_2 (0x1u << 20) /* two conversions: JSQ3 then JSQ4 into JDR1, JDR2 */
#define ADC_JSQR_JSQ3_POS 10u
#define ADC_JSQR_JSQ4_POS 15u
#define ADC_SMP_28 0x2u
#define ADC_SMP_480 0x7u
#define ADC_CCR REG32(0x40012304u)
#define ADC_CR1_SCAN (1u << 8)
#define ADC_CR2_ADON (1u << 0)
#define ADC_CR2_CONT (1u << 1)
#define ADC_CR2_DMA (1u << 8)
#define ADC_CR2_DDS (1u << 9)
#define ADC_CR2_SWSTART (1u << 30)
#define ADC_CCR_ADCPRE_DIV4 (0x1u << 16)
#define ADC_SMP_144 0x6u

#define DMA2_BASE 0x40026400u
#define DMA_SCR(b, s) REG32((b) + 0x10u + 0x18u * (s))
#define DMA_SNDTR(b, s) REG32((b) + 0x14u + 0x18u * (s))
#define DMA_SPAR(b, s) REG32((b) + 0x18u + 0x18u * (s))
#define DMA_SM0AR(b, s) REG32((b) + 0x1Cu + 0x18u * (s))
#define DMA_SCR_EN (1u << 0)
#define DMA_SCR_CIRC (1u << 8)
#define DMA_SCR_MINC (1u << 10)
#define DMA_SCR_PSIZE_16 (0x1u << 11)
#define DMA_SCR_MSIZE_16 (0x1u << 13)
#define DMA_SCR_CHSEL_POS 25u

/* ---- Independent watchdog ---- */
#define IWDG_KR REG32(0x40003000u)
#define IWDG_PR REG32(0x40003004u)
#define IWDG_RLR REG32(0x40003008u)
#define IWDG_SR REG32(0x4000300Cu)
#define IWDG_KEY_START 0xCCCCu
#define IWDG_KEY_UNLOCK 0x5555u
#define IWDG_KEY_REFRESH 0xAAAAu

static inline void nvic_enable(uint32_t irq, uint8_t priority)
{
    /* The STM32F4 implements the upper 4 bits of each priority byte. */
    NVIC_IPR(irq) = (uint8_t)(priority << 4);
    NVIC_ISER(irq >> 5) = 1u << (irq & 31u);
}

static inline void irq_disable(void)
{
    __asm__ __volatile__("cpsid i" ::: "memory");
}

static inline void irq_enable(void)
{
    __asm__ __volatile__("cpsie i" ::: "memory");
}

static inline uint32_t irq_save(void)
{
    uint32_t primask;
    __asm__ __volatile__("mrs %0, primask\n\tcpsid i" : "=r"(primask)::"memory");
    return primask;
}

static inline void irq_restore(uint32_t primask)
{
    __asm__ __volatile__("msr primask, %0" ::"r"(primask) : "memory");
}

static inline void wait_for_interrupt(void)
{
    __asm__ __volatile__("wfi");
}

#endif /* SOLARTRACK_STM32F4_REGS_H */

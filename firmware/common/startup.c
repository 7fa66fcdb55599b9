/*
 * Start-up code and vector table for the STM32F411 (hardware build) and STM32F405 (QEMU's
 * netduinoplus2): the first 86 device interrupts, which cover both parts. Every handler a
 * board does not define is a weak alias of Default_Handler, which the board also may
 * override (it puts the bridges in their safe state).
 */
#include <stdint.h>

#include "stm32f4_regs.h"

extern uint32_t _sidata; /* start of .data's image in flash */
extern uint32_t _sdata;
extern uint32_t _edata;
extern uint32_t _sbss;
extern uint32_t _ebss;
extern uint32_t _estack;

int main(void);
void Reset_Handler(void);
void Default_Handler(void);

/* Boards override what they use. */
void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void HardFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void MemManage_Handler(void) __attribute__((weak, alias("Default_Handler")));
void BusFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void UsageFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SVC_Handler(void) __attribute__((weak, alias("Default_Handler")));
void DebugMon_Handler(void) __attribute__((weak, alias("Default_Handler")));
void PendSV_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));
void ADC_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void TIM1_CC_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void TIM3_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void TIM4_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void USART1_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void USART2_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void TIM5_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void DMA2_Stream0_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));

#define N_DEVICE_IRQS 86u

typedef void (*vector_t)(void);

static void irq_entry(uint32_t irq);

__attribute__((section(".isr_vector"), used))
const vector_t vector_table[16u + N_DEVICE_IRQS] = {
    (vector_t)(uintptr_t)&_estack,
    Reset_Handler,
    NMI_Handler,
    HardFault_Handler,
    MemManage_Handler,
    BusFault_Handler,
    UsageFault_Handler,
    0, 0, 0, 0,
    SVC_Handler,
    DebugMon_Handler,
    0,
    PendSV_Handler,
    SysTick_Handler,
    /* Device interrupts by number (the vector tables of RM0383 and RM0090). */
    /*  0 */ Default_Handler,
    /*  1 */ Default_Handler,
    /*  2 */ Default_Handler,
    /*  3 */ Default_Handler,
    /*  4 */ Default_Handler,
    /*  5 */ Default_Handler,
    /*  6 */ Default_Handler,
    /*  7 */ Default_Handler,
    /*  8 */ Default_Handler,
    /*  9 */ Default_Handler,
    /* 10 */ Default_Handler,
    /* 11 */ Default_Handler,
    /* 12 */ Default_Handler,
    /* 13 */ Default_Handler,
    /* 14 */ Default_Handler,
    /* 15 */ Default_Handler,
    /* 16 */ Default_Handler,
    /* 17 */ Default_Handler,
    /* 18 */ ADC_IRQHandler,
    /* 19 */ Default_Handler,
    /* 20 */ Default_Handler,
    /* 21 */ Default_Handler,
    /* 22 */ Default_Handler,
    /* 23 */ Default_Handler,
    /* 24 */ Default_Handler,
    /* 25 */ Default_Handler,
    /* 26 */ Default_Handler,
    /* 27 */ TIM1_CC_IRQHandler,
    /* 28 */ Default_Handler,
    /* 29 */ TIM3_IRQHandler,
    /* 30 */ TIM4_IRQHandler,
    /* 31 */ Default_Handler,
    /* 32 */ Default_Handler,
    /* 33 */ Default_Handler,
    /* 34 */ Default_Handler,
    /* 35 */ Default_Handler,
    /* 36 */ Default_Handler,
    /* 37 */ USART1_IRQHandler,
    /* 38 */ USART2_IRQHandler,
    /* 39 */ Default_Handler,
    /* 40 */ Default_Handler,
    /* 41 */ Default_Handler,
    /* 42 */ Default_Handler,
    /* 43 */ Default_Handler,
    /* 44 */ Default_Handler,
    /* 45 */ Default_Handler,
    /* 46 */ Default_Handler,
    /* 47 */ Default_Handler,
    /* 48 */ Default_Handler,
    /* 49 */ Default_Handler,
    /* 50 */ TIM5_IRQHandler,
    /* 51 */ Default_Handler,
    /* 52 */ Default_Handler,
    /* 53 */ Default_Handler,
    /* 54 */ Default_Handler,
    /* 55 */ Default_Handler,
    /* 56 */ DMA2_Stream0_IRQHandler,
    /* 57 */ Default_Handler,
    /* 58 */ Default_Handler,
    /* 59 */ Default_Handler,
    /* 60 */ Default_Handler,
    /* 61 */ Default_Handler,
    /* 62 */ Default_Handler,
    /* 63 */ Default_Handler,
    /* 64 */ Default_Handler,
    /* 65 */ Default_Handler,
    /* 66 */ Default_Handler,
    /* 67 */ Default_Handler,
    /* 68 */ Default_Handler,
    /* 69 */ Default_Handler,
    /* 70 */ Default_Handler,
    /* 71 */ Default_Handler,
    /* 72 */ Default_Handler,
    /* 73 */ Default_Handler,
    /* 74 */ Default_Handler,
    /* 75 */ Default_Handler,
    /* 76 */ Default_Handler,
    /* 77 */ Default_Handler,
    /* 78 */ Default_Handler,
    /* 79 */ Default_Handler,
    /* 80 */ Default_Handler,
    /* 81 */ Default_Handler,
    /* 82 */ Default_Handler,
    /* 83 */ Default_Handler,
    /* 84 */ Default_Handler,
    /* 85 */ Default_Handler,
};

void Reset_Handler(void)
{
    /* Full access to CP10 and CP11 (the FPU) before any code that may use it. */
    SCB_CPACR |= (0xFu << 20);
    __asm__ __volatile__("dsb\n\tisb" ::: "memory");

    uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = &_sbss; dst < &_ebss;) {
        *dst++ = 0u;
    }
    (void)main();
    for (;;) {
        wait_for_interrupt();
    }
}

void __attribute__((weak)) board_fault(void)
{
}

void Default_Handler(void)
{
    /* An unexpected exception: the board's safe state, then wait for the independent
     * watchdog (hardware build) or a debugger. */
    board_fault();
    irq_entry(SCB_ICSR & 0x1FFu);
}

static void irq_entry(uint32_t vector)
{
    volatile uint32_t active = vector; /* visible in a debugger */
    (void)active;
    irq_disable();
    for (;;) {
    }
}

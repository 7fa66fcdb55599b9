/*
 * STM32F411 clock tree (RM0383, section 6): HSI 16 MHz / PLLM 8 = 2 MHz at the VCO input,
 * x PLLN 100 = 200 MHz VCO, / PLLP 2 = 100 MHz SYSCLK (PLLQ 4: 50 MHz, unused); AHB 100 MHz,
 * APB1 / 2 = 50 MHz (its limit), APB2 100 MHz. 100 MHz needs voltage scale 1 and 3 flash wait
 * states at 2.7-3.6 V.
 */
#include "clock.h"

#include "stm32f4_regs.h"

static bool wait_set(volatile uint32_t *reg, uint32_t mask, uint32_t value)
{
    for (uint32_t n = 0; n < CLOCK_READY_POLLS; n++) {
        if ((*reg & mask) == value) {
            return true;
        }
    }
    return false;
}

static void hsi_only(clock_info_t *info)
{
    /* Back to the HSI with undivided buses: everything runs at 16 MHz. */
    RCC_CFGR = (RCC_CFGR & ~(RCC_CFGR_SW_MASK | RCC_CFGR_HPRE_MASK | RCC_CFGR_PPRE1_MASK |
                             RCC_CFGR_PPRE2_MASK)) | RCC_CFGR_SW_HSI;
    RCC_CR &= ~RCC_CR_PLLON;
    info->sysclk_hz = 16000000u;
    info->pclk1_hz = 16000000u;
    info->pclk2_hz = 16000000u;
    info->tim_apb1_hz = 16000000u;
    info->tim_apb2_hz = 16000000u;
    info->pll = false;
}

void clock_init_100mhz(clock_info_t *info)
{
    info->timeouts = 0u;
    RCC_CR |= RCC_CR_HSION;
    if (!wait_set(&RCC_CR, RCC_CR_HSIRDY, RCC_CR_HSIRDY)) {
        info->timeouts |= CLOCK_TIMEOUT_HSI;
    }
    /* Make sure the HSI drives the system while the PLL is (re)configured. */
    hsi_only(info);

    RCC_APB1ENR |= RCC_APB1ENR_PWR;
    (void)RCC_APB1ENR;
    PWR_CR = (PWR_CR & ~PWR_CR_VOS_MASK) | PWR_CR_VOS_SCALE1;

    /* Wait states first: they must cover the faster clock before the switch. */
    FLASH_ACR = (FLASH_ACR & ~FLASH_ACR_LATENCY_MASK) | 3u | FLASH_ACR_PRFTEN |
                FLASH_ACR_ICEN | FLASH_ACR_DCEN;
    RCC_PLLCFGR = (RCC_PLLCFGR & ~RCC_PLLCFGR_FIELDS) | (8u << RCC_PLLCFGR_PLLM_POS) |
                  (100u << RCC_PLLCFGR_PLLN_POS) | (0u << RCC_PLLCFGR_PLLP_POS) |
                  (4u << RCC_PLLCFGR_PLLQ_POS); /* PLLSRC = HSI, PLLP = 2 */
    RCC_CFGR = (RCC_CFGR & ~(RCC_CFGR_HPRE_MASK | RCC_CFGR_PPRE1_MASK | RCC_CFGR_PPRE2_MASK)) |
               RCC_CFGR_PPRE1_DIV2;
    RCC_CR |= RCC_CR_PLLON;
    if (!wait_set(&RCC_CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY)) {
        info->timeouts |= CLOCK_TIMEOUT_PLL;
        hsi_only(info);
        return;
    }
    /* VOSRDY becomes valid once the PLL runs; a time-out there is recorded, not fatal
     * (scale 1 is requested above and the regulator settles within microseconds). */
    if (!wait_set(&PWR_CSR, PWR_CSR_VOSRDY, PWR_CSR_VOSRDY)) {
        info->timeouts |= CLOCK_TIMEOUT_VOS;
    }
    RCC_CFGR = (RCC_CFGR & ~RCC_CFGR_SW_MASK) | RCC_CFGR_SW_PLL;
    if (!wait_set(&RCC_CFGR, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL)) {
        info->timeouts |= CLOCK_TIMEOUT_SWS;
        hsi_only(info);
        return;
    }
    info->sysclk_hz = 100000000u;
    info->pclk1_hz = 50000000u;
    info->pclk2_hz = 100000000u;
    info->tim_apb1_hz = 100000000u;
    info->tim_apb2_hz = 100000000u;
    info->pll = true;
}

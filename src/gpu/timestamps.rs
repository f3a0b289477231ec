//! GPU timestamp queries: one query before the first pass and one after each pass.

use super::{Context, Result, VkContext};
use ash::vk;
use std::sync::Arc;

pub struct Timestamps {
    ctx: Arc<Context>,
    pool: vk::QueryPool,
    capacity: u32,
    used: u32,
}

impl Timestamps {
    pub fn new(ctx: &Arc<Context>, capacity: u32) -> Result<Timestamps> {
        let ci = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(capacity);
        // SAFETY: live device.
        let pool = unsafe { ctx.device.create_query_pool(&ci, None) }.what("timestamp query pool")?;
        Ok(Timestamps { ctx: ctx.clone(), pool, capacity, used: 0 })
    }

    /// Reset all queries (records into `cmd`; must precede any `mark`).
    pub fn reset(&mut self, cmd: vk::CommandBuffer) {
        // SAFETY: recording command buffer, pool live.
        unsafe { self.ctx.device.cmd_reset_query_pool(cmd, self.pool, 0, self.capacity) };
        self.used = 0;
    }

    /// Write a timestamp once all previous commands have completed.
    pub fn mark(&mut self, cmd: vk::CommandBuffer) {
        assert!(self.used < self.capacity, "timestamp pool too small");
        // SAFETY: recording command buffer, query index in range and reset.
        unsafe {
            self.ctx.device.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::ALL_COMMANDS, self.pool, self.used)
        };
        self.used += 1;
    }

    /// Milliseconds between consecutive marks, after the command buffer has completed.
    pub fn intervals_ms(&self) -> Result<Vec<f64>> {
        if self.used < 2 {
            return Ok(Vec::new());
        }
        let mut ticks = vec![0u64; self.used as usize];
        // SAFETY: the submission that wrote these queries has completed (caller waited).
        unsafe {
            self.ctx.device.get_query_pool_results(
                self.pool,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .what("vkGetQueryPoolResults")?;
        let ns = self.ctx.timestamp_period;
        Ok(ticks.windows(2).map(|w| w[1].wrapping_sub(w[0]) as f64 * ns / 1e6).collect())
    }
}

impl Drop for Timestamps {
    fn drop(&mut self) {
        // SAFETY: not in use.
        unsafe { self.ctx.device.destroy_query_pool(self.pool, None) };
    }
}

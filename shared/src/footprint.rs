//! What a configuration will hold in memory, estimated before anything is allocated, so that a
//! size the machine cannot hold is refused by name instead of aborting on a failed allocation.

use crate::ddpg_config::DdpgConfig;

/// Copies of an agent's parameters that training keeps: online, target, Adam's two moments and
/// the gradient.
const PARAMETER_COPIES: u128 = 5;

/// Bytes of a replay of `capacity` entries: observation and next observation, action and both
/// rewards as f32, a flag byte and the acting policy's version (u64).
pub fn replay_bytes(obs: usize, act: usize, capacity: usize) -> u128 {
    let entry = 4 * (2 * obs as u128 + act as u128 + 2) + 1 + 8;
    entry.saturating_mul(capacity as u128)
}

/// Bytes an agent of `cfg` holds for observations of `obs` and actions of `act`: its actor and
/// critics in every copy training keeps, and the activations and gradients of one minibatch.
pub fn agent_bytes(cfg: &DdpgConfig, obs: usize, act: usize) -> u128 {
    let (o, a, h1, h2) = (obs as u128, act as u128, cfg.hidden1 as u128, cfg.hidden2 as u128);
    let k = cfg.critics as u128;
    let actor = (o + 1) * h1 + (h1 + 1) * h2 + (h2 + 1) * a;
    let critic = (o + a + 1) * h1 + (h1 + 1) * h2 + h2 + 1;
    let params = actor.saturating_add(k.saturating_mul(critic));
    let widths = o + a + h1 + h2;
    // Each network's layers, kept for the backward pass and again as gradients, per minibatch
    // (one per critic with per-critic batches).
    let batches = cfg.minibatches() as u128;
    let activations = (cfg.batch_size as u128)
        .saturating_mul(k + 1)
        .saturating_mul(widths)
        .saturating_mul(2 * batches);
    4u128.saturating_mul(
        params
            .saturating_mul(PARAMETER_COPIES)
            .saturating_add(activations),
    )
}

/// The machine's physical memory in bytes (`MemTotal` of `/proc/meminfo`), when it can be read.
pub fn physical_memory() -> Option<u128> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u128 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Refuses `parts` (name, bytes) whose sum is more than `available` bytes, naming each part and
/// `remedy`, what to lower.
pub fn check(parts: &[(&str, u128)], available: Option<u128>, remedy: &str) -> Result<(), String> {
    let Some(available) = available else {
        return Ok(());
    };
    let total = parts.iter().fold(0u128, |t, (_, b)| t.saturating_add(*b));
    if total <= available {
        return Ok(());
    }
    let gb = |b: u128| b as f64 / 1e9;
    let each: Vec<String> = parts
        .iter()
        .map(|(name, b)| format!("{name} {:.1} GB", gb(*b)))
        .collect();
    Err(format!(
        "this needs about {:.1} GB of memory ({}), more than this machine's {:.1} GB: lower {remedy}",
        gb(total),
        each.join(", "),
        gb(available)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_agent_counts_its_parameters_five_times() {
        let cfg = DdpgConfig {
            critics: 1,
            batch_size: 1,
            ..DdpgConfig::default()
        };
        // Actor 3→400→300→2 and critic 5→400→300→1, as a hand count.
        let actor = 3 * 400 + 400 + 400 * 300 + 300 + 300 * 2 + 2;
        let critic = 5 * 400 + 400 + 400 * 300 + 300 + 300 + 1;
        let activations = 2 * (3 + 2 + 400 + 300) * 2;
        assert_eq!(agent_bytes(&cfg, 3, 2), 4 * (5 * (actor + critic) + activations));
        assert_eq!(replay_bytes(3, 2, 10), 10 * (4 * (6 + 2 + 2) + 9));
    }

    #[test]
    fn a_size_beyond_the_machine_is_refused_by_its_parts() {
        let parts = [("replay", 6_000_000_000), ("reset agent", 5_000_000_000)];
        assert!(check(&parts, Some(12_000_000_000), "x").is_ok());
        assert!(
            check(&parts, None, "x").is_ok(),
            "unknown memory: nothing to check"
        );
        let e = check(&parts, Some(8_000_000_000), "replay_capacity").unwrap_err();
        assert!(e.contains("11.0 GB") && e.contains("replay 6.0 GB"), "{e}");
        assert!(e.contains("8.0 GB") && e.contains("lower replay_capacity"), "{e}");
        let huge = DdpgConfig {
            critics: usize::MAX,
            hidden1: usize::MAX,
            ..DdpgConfig::default()
        };
        assert_eq!(
            agent_bytes(&huge, usize::MAX, 1),
            u128::MAX,
            "saturates, never wraps"
        );
        assert!(physical_memory().is_some_and(|m| m > 0));
    }
}

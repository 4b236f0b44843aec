//! The live view: the run's channels served by the Foxglove SDK's WebSocket server on
//! loopback (subprotocol `foxglove.sdk.v1`), and a pacer that holds the run to the wall
//! clock so a person can watch it (`tactus run --live --realtime`).

use super::LogError;
use crate::runtime::{Recorder, RunEvent, TickRecord};
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Context, PartialMetadata, RawChannel, WebSocketServerHandle};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The port Foxglove's "Open connection" dialog suggests.
pub const DEFAULT_PORT: u16 = 8765;
/// Loopback only: the live view is for the person at this machine.
pub const HOST: &str = "127.0.0.1";
/// Time given to the clients to receive what is queued before the server stops.
const LINGER: Duration = Duration::from_millis(300);
/// Most the server waits for its connections to close once stopped. A client that stops
/// reading (its socket full) or never finishes its handshake (an idle TCP connection)
/// would hold a graceful shutdown forever: past this its connection is dropped.
pub const CLOSE_WAIT: Duration = Duration::from_millis(500);

/// A running WebSocket server on the run's context.
pub struct LiveServer {
    handle: WebSocketServerHandle,
}

impl LiveServer {
    /// Serve every channel of `ctx` on `127.0.0.1:port` (0: any free port). `/plan` and
    /// `/parts` are logged once at the start of the run, so a client that subscribes later
    /// gets them sent on subscription (`latched`: each channel and its message).
    pub fn start(
        ctx: &Arc<Context>,
        port: u16,
        latched: Vec<(Arc<RawChannel>, Arc<Vec<u8>>)>,
    ) -> Result<LiveServer, LogError> {
        let handle = ctx
            .websocket_server()
            .name("tactus")
            .bind(HOST, port)
            .listener(Arc::new(Latch {
                latched,
                sent: Default::default(),
            }))
            .start_blocking()
            .map_err(|source| LogError::Serve { port, source })?;
        Ok(LiveServer { handle })
    }

    pub fn port(&self) -> u16 {
        self.handle.port()
    }

    /// Let connected clients drain their queues, then close their connections: gracefully
    /// within [`CLOSE_WAIT`], else by dropping them (the SDK aborts a connection's task when
    /// its shutdown handle is dropped). Never waits on a client for longer.
    pub fn stop(self) {
        if self.handle.client_count() > 0 {
            std::thread::sleep(LINGER);
        }
        let shutdown = self.handle.stop();
        match tokio::runtime::Builder::new_current_thread().enable_time().build() {
            Ok(runtime) => {
                // On a timeout the future, and with it the handle, is dropped.
                let _ = runtime.block_on(async { tokio::time::timeout(CLOSE_WAIT, shutdown.wait()).await });
            }
            Err(_) => shutdown.detach_all(),
        }
    }
}

/// Sends `/plan`'s and `/parts`'s one message to each client that subscribes to them (and
/// to that client only), once per connection: each send queues a copy for the client (a
/// mesh part's `/parts` can be tens of MB), and a client that subscribed and unsubscribed
/// again and again without reading grew the server by 170 MB/s (tester round 12). A
/// client that wants them again reconnects.
struct Latch {
    latched: Vec<(Arc<RawChannel>, Arc<Vec<u8>>)>,
    /// The (connection, channel) pairs already sent: at most one per latched channel and
    /// connection.
    sent: std::sync::Mutex<std::collections::HashSet<(foxglove::websocket::ClientId, foxglove::ChannelId)>>,
}

impl ServerListener for Latch {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        // Without a sink id the message would go to every sink, the MCAP file included.
        let Some(sink) = client.sink_id() else {
            return;
        };
        for (latched, bytes) in &self.latched {
            if channel.id() != latched.id() {
                continue;
            }
            let first = self
                .sent
                .lock()
                .map_or(true, |mut sent| sent.insert((client.id(), channel.id())));
            if first {
                latched.log_with_meta_to_sink(bytes, PartialMetadata::with_log_time(0u64), Some(sink));
            }
        }
    }
}

/// Holds the run to the wall clock: each tick waits until the wall time since the first
/// tick has caught up with the simulated time. It sleeps only when ahead by more than
/// `SLACK`, so the OS's sleep granularity does not slow the run below real time.
#[derive(Default)]
pub struct Pacer {
    start: Option<(Instant, f64)>,
}

const SLACK: Duration = Duration::from_millis(2);

impl Recorder for Pacer {
    fn needs_condition(&self) -> bool {
        false
    }

    fn tick(&mut self, record: &TickRecord) {
        let (wall0, sim0) = *self.start.get_or_insert((Instant::now(), record.time));
        let due = Duration::from_secs_f64((record.time - sim0).max(0.0));
        let ahead = due.saturating_sub(wall0.elapsed());
        if ahead > SLACK {
            std::thread::sleep(ahead);
        }
    }

    fn event(&mut self, _event: &RunEvent) {}
}

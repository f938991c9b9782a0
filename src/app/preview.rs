//! What-if preview: after a change, the whole run with the edited settings is simulated in the
//! background and its final metrics are shown next to the live ones.

use std::sync::{Arc, Mutex, PoisonError, mpsc};

use super::panel::Preview;
use covtune_core::preset::Preset;
use covtune_core::setup::Setup;

/// A background thread that simulates whole runs; only the newest request counts.
pub struct Previewer {
    requests: mpsc::Sender<Preset>,
    result: Arc<Mutex<(Option<Preset>, Preview)>>,
}

impl Previewer {
    /// Starts the thread; `repaint` is called when a result is ready.
    pub fn spawn(repaint: Box<dyn Fn() + Send>) -> std::io::Result<Self> {
        let (requests, rx) = mpsc::channel::<Preset>();
        let result = Arc::new(Mutex::new((None, Preview::None)));
        let shared = result.clone();
        std::thread::Builder::new()
            .name("covtune-preview".to_owned())
            .spawn(move || {
                // Whole runs in the background: the UI and the live run come first.
                super::background::lower_priority();
                while let Ok(mut preset) = rx.recv() {
                    // Skip to the newest request.
                    while let Ok(newer) = rx.try_recv() {
                        preset = newer;
                    }
                    let preview = match Setup::build(preset.clone(), None) {
                        Ok(setup) => {
                            let trace = setup.run(&mut |_| {});
                            Preview::Done(Box::new(setup.metrics(&trace)))
                        }
                        Err(e) => Preview::Failed(e.to_string()),
                    };
                    let mut r = shared.lock().unwrap_or_else(PoisonError::into_inner);
                    // Publish only if no newer request replaced this one meanwhile.
                    if r.0.as_ref() == Some(&preset) {
                        r.1 = preview;
                    }
                    drop(r);
                    repaint();
                }
            })?;
        Ok(Self { requests, result })
    }

    /// Asks for a preview of `preset` (replaces any pending one).
    pub fn request(&self, preset: Preset) {
        let mut r = self.result.lock().unwrap_or_else(PoisonError::into_inner);
        if r.0.as_ref() == Some(&preset) {
            return;
        }
        *r = (Some(preset.clone()), Preview::Pending);
        if self.requests.send(preset).is_err() {
            r.1 = Preview::Failed("the what-if thread stopped".to_owned());
        }
    }

    /// The preview of the newest request.
    pub fn latest(&self) -> Preview {
        match self.result.lock() {
            Ok(r) => r.1.clone(),
            // The what-if thread panicked while publishing: say so rather than show nothing.
            Err(_) => Preview::Failed("the what-if thread stopped (it panicked)".to_owned()),
        }
    }
}

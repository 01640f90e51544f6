//! A node (or launch) a test started, killed and reaped when the test ends,
//! also by a failed assertion: a failed test leaves no process behind.

pub struct KillOnDrop(pub std::process::Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

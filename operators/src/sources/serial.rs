//! Serial lines (a `tty` path) as async byte streams, without a C library: the device is
//! opened non-blocking, put in raw mode at the given baud rate with termios (8 data bits, no
//! parity, one stop bit, no flow control), and read and written through tokio's `AsyncFd`, so
//! no runtime thread ever blocks on it. Unix only. Also pseudo-terminal pairs, for tests and
//! for emulators a program can open as if it were the device.

use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use tokio::io::unix::AsyncFd;

/// An open serial line.
pub struct Serial {
    fd: AsyncFd<OwnedFd>,
}

fn check(rc: libc::c_int, what: &str) -> io::Result<()> {
    if rc < 0 {
        let e = io::Error::last_os_error();
        Err(io::Error::new(e.kind(), format!("{what}: {e}")))
    } else {
        Ok(())
    }
}

fn speed(baud: u32) -> io::Result<libc::speed_t> {
    Ok(match baud {
        9600 => libc::B9600,
        19200 => libc::B19200,
        38400 => libc::B38400,
        57600 => libc::B57600,
        115200 => libc::B115200,
        230400 => libc::B230400,
        460800 => libc::B460800,
        921600 => libc::B921600,
        other => {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("baud rate {other} is not one of 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600"),
            ))
        }
    })
}

/// Raw mode at `baud` (None: the speed is left as it is, as on a pseudo-terminal).
fn raw(fd: libc::c_int, baud: Option<u32>) -> io::Result<()> {
    // SAFETY: `fd` is an open descriptor; termios is plain data filled by tcgetattr.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        check(libc::tcgetattr(fd, &mut t), "tcgetattr")?;
        libc::cfmakeraw(&mut t);
        t.c_cflag |= libc::CLOCAL | libc::CREAD;
        t.c_cflag &= !(libc::CSTOPB | libc::PARENB | libc::CRTSCTS);
        if let Some(b) = baud {
            let s = speed(b)?;
            check(libc::cfsetispeed(&mut t, s), "cfsetispeed")?;
            check(libc::cfsetospeed(&mut t, s), "cfsetospeed")?;
        }
        check(libc::tcsetattr(fd, libc::TCSANOW, &t), "tcsetattr")
    }
}

impl Serial {
    /// Opens `path` in raw mode at `baud`.
    pub fn open(path: &str, baud: u32) -> io::Result<Serial> {
        let c = std::ffi::CString::new(path)
            .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "a NUL in the path"))?;
        // SAFETY: a valid C string; the descriptor returned is owned below.
        let fd = unsafe {
            libc::open(
                c.as_ptr(),
                libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK | libc::O_CLOEXEC,
            )
        };
        check(fd, path)?;
        // SAFETY: `fd` was just opened and is owned by no one else.
        let owned = unsafe { OwnedFd::from_raw_fd(fd) };
        raw(fd, Some(baud))?;
        Serial::register(owned)
    }

    fn from_fd(owned: OwnedFd) -> io::Result<Serial> {
        let fd = owned.as_raw_fd();
        // SAFETY: `fd` is open; the flags are read then written back with O_NONBLOCK added.
        unsafe {
            let flags = libc::fcntl(fd, libc::F_GETFL);
            check(flags, "fcntl")?;
            check(
                libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK),
                "fcntl",
            )?;
        }
        raw(fd, None)?;
        Serial::register(owned)
    }

    fn register(owned: OwnedFd) -> io::Result<Serial> {
        // SAFETY: the descriptor is owned by the AsyncFd from here on: it stays open, and the
        // same, until the AsyncFd is dropped.
        let fd = unsafe { AsyncFd::register(owned) }?;
        Ok(Serial { fd })
    }

    /// Reads what has arrived (waiting for at least a byte).
    pub async fn read(&self, buf: &mut [u8]) -> io::Result<usize> {
        loop {
            let mut guard = self.fd.readable().await?;
            match guard.try_io(|fd| {
                // SAFETY: `buf` is valid for `buf.len()` bytes.
                let n = unsafe { libc::read(fd.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) };
                if n < 0 {
                    Err(io::Error::last_os_error())
                } else {
                    Ok(n as usize)
                }
            }) {
                Ok(r) => return r,
                Err(_would_block) => continue,
            }
        }
    }

    /// Writes all of `bytes`.
    pub async fn write_all(&self, mut bytes: &[u8]) -> io::Result<()> {
        while !bytes.is_empty() {
            let mut guard = self.fd.writable().await?;
            match guard.try_io(|fd| {
                // SAFETY: `bytes` is valid for `bytes.len()` bytes.
                let n = unsafe { libc::write(fd.as_raw_fd(), bytes.as_ptr().cast(), bytes.len()) };
                if n < 0 {
                    Err(io::Error::last_os_error())
                } else {
                    Ok(n as usize)
                }
            }) {
                Ok(Ok(n)) => bytes = &bytes[n..],
                Ok(Err(e)) => return Err(e),
                Err(_would_block) => continue,
            }
        }
        Ok(())
    }
}

/// A pseudo-terminal pair: the controlling side (an emulator's end) and the path of the
/// other, which a program opens as if it were a serial device.
pub fn pty() -> io::Result<(Serial, String)> {
    // SAFETY: posix_openpt returns an owned descriptor; grantpt/unlockpt/ptsname_r act on it.
    unsafe {
        let fd = libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY | libc::O_CLOEXEC);
        check(fd, "posix_openpt")?;
        let owned = OwnedFd::from_raw_fd(fd);
        check(libc::grantpt(fd), "grantpt")?;
        check(libc::unlockpt(fd), "unlockpt")?;
        let mut name = [0 as libc::c_char; 128];
        // ptsname_r returns 0 or an error number.
        let rc = libc::ptsname_r(fd, name.as_mut_ptr(), name.len());
        if rc != 0 {
            return Err(io::Error::from_raw_os_error(rc));
        }
        let path = std::ffi::CStr::from_ptr(name.as_ptr())
            .to_string_lossy()
            .into_owned();
        Ok((Serial::from_fd(owned)?, path))
    }
}
